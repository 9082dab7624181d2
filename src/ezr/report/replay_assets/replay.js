// ezr replay: the walk written by ezr.report.replay_scene, drawn with three.js (MeshCat's
// viewer bundle) and plotly.js, both inline. World frame: z up, metres, seconds.
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("ezr-data").textContent);
  const THREE = MeshCat.THREE;
  const COLORS = {
    zmp: 0x22b14c, zmpRef: 0xd62728, com: 0x202020, dcm: 0x7b3fbf, force: 0x1f77b4,
    polygon: 0x555555, planned: 0x3060c0, landed: 0x1d7a3a, ghost: 0x3d7be0, push: 0xd62728,
  };

  function buffer(b64) {
    const s = atob(b64);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u.buffer;
  }
  const f32 = (b64) => new Float32Array(buffer(b64));
  const hex = (c) => "#" + c.toString(16).padStart(6, "0");

  // --- the 3-D view -------------------------------------------------------------------
  const viewer = new MeshCat.Viewer(document.getElementById("scene"));
  viewer.gui.domElement.style.display = "none";
  viewer.set_property(["Grid"], "visible", false);
  viewer.set_property(["Axes"], "visible", false);
  viewer.set_property(["Background"], "top_color", [0.97, 0.97, 0.98]);
  viewer.set_property(["Background"], "bottom_color", [0.82, 0.85, 0.9]);
  const world = new THREE.Group();
  viewer.scene.add(world);
  const grid = new THREE.GridHelper(20, 200, 0x9aa3ad, 0xc4cad1);
  grid.rotateX(Math.PI / 2);
  world.add(grid);

  // The frames' arrays, by name: "t", "body.pos", "body.quat", "ghost.pos", ... and the
  // overlays'. A live view appends blocks of frames as the simulation makes them; an
  // array a block lacks stays empty (its overlay hidden).
  const B = D.bodies.length;
  const OVERLAYS = ["polygon", "zmp", "zmp_ref", "com", "dcm", "force", "cop",
                    "margin"];
  const store = {};
  let F = 0, T = new Float32Array(0);
  function grow(key, add) {
    const old = store[key];
    if (!old || old.length === 0) { store[key] = add; return; }
    const both = new add.constructor(old.length + add.length);
    both.set(old);
    both.set(add, old.length);
    store[key] = both;
  }
  function load(block) {
    const add = { "t": f32(block.t) };
    for (const who of ["body", "ghost"]) {
      if (block[who]) {
        add[who + ".pos"] = f32(block[who].pos);
        add[who + ".quat"] = f32(block[who].quat);
      }
    }
    for (const key of OVERLAYS) if (block[key]) add[key] = f32(block[key]);
    if (block.support) add.support = new Int32Array(buffer(block.support));
    for (const key of Object.keys(add)) grow(key, add[key]);
    T = store.t;
    F = T.length;
  }
  const empty = new Float32Array(0);
  const arr = new Proxy({}, { get: (_, key) => store[key] || empty });
  load(D.frames);

  function shapeGeometry(s, meshCache) {
    const z = s.size;
    let g;
    switch (s.type) {
      case "box": return new THREE.BoxGeometry(2 * z[0], 2 * z[1], 2 * z[2]);
      case "sphere": return new THREE.SphereGeometry(z[0], 20, 14);
      case "ellipsoid":
        g = new THREE.SphereGeometry(1, 20, 14);
        g.scale(z[0], z[1], z[2]);
        return g;
      case "cylinder":
        g = new THREE.CylinderGeometry(z[0], z[0], 2 * z[1], 24);
        g.rotateX(Math.PI / 2);
        return g;
      case "capsule": {
        const pts = [];
        for (let i = 0; i <= 8; i++) {
          const a = -Math.PI / 2 + (i / 8) * Math.PI / 2;
          pts.push(new THREE.Vector2(z[0] * Math.cos(a), -z[1] + z[0] * Math.sin(a)));
        }
        for (let i = 0; i <= 8; i++) {
          const a = (i / 8) * Math.PI / 2;
          pts.push(new THREE.Vector2(z[0] * Math.cos(a), z[1] + z[0] * Math.sin(a)));
        }
        g = new THREE.LatheGeometry(pts, 20);
        g.rotateX(Math.PI / 2);
        return g;
      }
      case "mesh": {
        if (!meshCache[s.mesh]) {
          const m = D.meshes[s.mesh];
          g = new THREE.BufferGeometry();
          g.setAttribute("position", new THREE.BufferAttribute(f32(m.vertices), 3));
          const faces = buffer(m.faces);
          g.setIndex(new THREE.BufferAttribute(
            m.index === "uint32" ? new Uint32Array(faces) : new Uint16Array(faces), 1));
          g.computeVertexNormals();
          meshCache[s.mesh] = g;
        }
        return meshCache[s.mesh];
      }
    }
    throw new Error("unknown shape " + s.type);
  }

  function makeRobot(material) {
    const meshCache = {};
    const links = [];
    const root = new THREE.Group();
    for (let b = 0; b < B; b++) {
      const link = new THREE.Group();
      link.matrixAutoUpdate = false;
      links.push(link);
      root.add(link);
    }
    for (const s of D.shapes) {
      const mesh = new THREE.Mesh(shapeGeometry(s, meshCache), material);
      mesh.position.set(s.pos[0], s.pos[1], s.pos[2]);
      mesh.quaternion.set(s.quat[1], s.quat[2], s.quat[3], s.quat[0]);
      links[s.body].add(mesh);
    }
    world.add(root);
    return { root, links };
  }

  function poser(who) {
    const p = new THREE.Vector3(), q = new THREE.Quaternion(), one = new THREE.Vector3(1, 1, 1);
    return function (robot, k) {
      const pos = store[who + ".pos"], quat = store[who + ".quat"];
      if (!pos || 3 * (k * B + B) > pos.length) return;
      for (let b = 0; b < B; b++) {
        const i = k * B + b;
        p.set(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
        q.set(quat[4 * i + 1], quat[4 * i + 2], quat[4 * i + 3], quat[4 * i]);
        robot.links[b].matrix.compose(p, q, one);
        robot.links[b].matrixWorldNeedsUpdate = true;
      }
    };
  }

  const robot = makeRobot(new THREE.MeshLambertMaterial({ color: D.color }));
  const poseRobot = poser("body");
  const ghost = D.has_ghost ? makeRobot(new THREE.MeshLambertMaterial({
    color: COLORS.ghost, transparent: true, opacity: 0.22, depthWrite: false })) : null;
  const poseGhost = poser("ghost");
  const bodyPos = () => store["body.pos"] || empty;

  // --- overlays -----------------------------------------------------------------------
  const overlay = new THREE.Group();
  world.add(overlay);

  // Overlays are drawn over the robot (no depth test): the CoM is inside the body, the
  // forces start under the feet.
  function onTop(object) {
    object.traverse((o) => {
      if (o.material) o.material.depthTest = false;
      o.renderOrder = 10;
    });
    return object;
  }
  const size = D.com_height;
  function dot(color, radius, parent) {
    const m = new THREE.Mesh(new THREE.SphereGeometry(radius * size, 16, 10),
                             new THREE.MeshBasicMaterial({ color }));
    (parent || overlay).add(onTop(m));
    return m;
  }
  function line(points, color, opacity, parent, loop) {
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(new Float32Array(points), 3));
    const mat = new THREE.LineBasicMaterial({ color, transparent: opacity < 1, opacity });
    const l = loop ? new THREE.LineLoop(g, mat) : new THREE.Line(g, mat);
    (parent || overlay).add(l);
    return l;
  }

  const polygonFill = new THREE.Mesh(new THREE.BufferGeometry(), new THREE.MeshBasicMaterial({
    color: COLORS.polygon, transparent: true, opacity: 0.18, depthWrite: false,
    side: THREE.DoubleSide }));
  overlay.add(polygonFill);
  const polygonEdge = line(new Array(24).fill(0), COLORS.polygon, 1, overlay, true);
  const zmpDot = dot(COLORS.zmp, 0.022);
  const zmpRefDot = dot(COLORS.zmpRef, 0.016);
  const dcmDot = dot(COLORS.dcm, 0.018);
  const comDot = dot(COLORS.com, 0.03);
  const comFoot = dot(COLORS.com, 0.012);
  const comDrop = onTop(line([0, 0, 0, 0, 0, 1], COLORS.com, 0.6));
  const up = new THREE.Vector3(0, 0, 1);
  const arrows = [0, 1].map(() => {
    const a = new THREE.ArrowHelper(up, new THREE.Vector3(), 0.1, COLORS.force, 0.04, 0.025);
    overlay.add(onTop(a));
    return a;
  });
  const weight = D.mass * D.gravity;
  const forceScale = 0.5 * D.com_height / weight;  // the robot's weight: half its CoM height

  // The planned ZMP path and the planned CoM path, over the whole walk.
  const planZmp = f32(D.paths.zmp_ref), planCom = f32(D.paths.com_ref);
  const zPath = [], cPath = [];
  for (let k = 0; k < planZmp.length / 2; k++) {
    zPath.push(planZmp[2 * k], planZmp[2 * k + 1], 0.002);
    cPath.push(planCom[3 * k], planCom[3 * k + 1], planCom[3 * k + 2]);
  }
  line(zPath, COLORS.zmpRef, 0.45);
  line(cPath, COLORS.com, 0.25);

  // Footsteps: planned soles always, landed ones from their touch-down.
  const steps = D.footsteps;
  function sole(x, y, yaw, color, opacity) {
    const c = Math.cos(yaw), s = Math.sin(yaw), a = steps.length / 2, b = steps.width / 2;
    const pts = [];
    for (const [u, v] of [[a, b], [-a, b], [-a, -b], [a, -b]]) {
      pts.push(x + c * u - s * v, y + s * u + c * v, 0.0015);
    }
    return line(pts, color, opacity, overlay, true);
  }
  for (const [x, y, yaw] of steps.planned) sole(x, y, yaw, COLORS.planned, 0.8);
  const landed = steps.landed.map(([t, x, y, yaw]) => ({ t, line: sole(x, y, yaw, COLORS.landed, 1) }));

  let pushArrow = null, pushBody = 0;
  if (D.push) {
    const f = D.push.force_n;
    const dir = new THREE.Vector3(f[0], f[1], f[2]);
    const n = dir.length();
    pushArrow = new THREE.ArrowHelper(dir.normalize(), new THREE.Vector3(),
      Math.min(0.8, 0.15 + 0.6 * n / weight), COLORS.push, 0.06, 0.04);
    world.add(onTop(pushArrow));
    pushBody = Math.max(0, D.bodies.indexOf(D.push.body));
  }

  function finite(...v) { return v.every(Number.isFinite); }

  function drawOverlays(k) {
    const poly = [];
    for (let i = 0; i < 8; i++) {
      const x = arr.polygon[16 * k + 2 * i], y = arr.polygon[16 * k + 2 * i + 1];
      if (finite(x, y)) poly.push(new THREE.Vector2(x, y));
    }
    const edge = polygonEdge.geometry.attributes.position;
    poly.forEach((p, i) => edge.setXYZ(i, p.x, p.y, 0.001));
    edge.needsUpdate = true;
    polygonEdge.geometry.setDrawRange(0, poly.length);
    polygonFill.geometry.dispose();
    polygonFill.geometry = poly.length >= 3 ? new THREE.ShapeGeometry(new THREE.Shape(poly))
                                            : new THREE.BufferGeometry();
    polygonFill.position.z = 0.0008;
    place(zmpDot, arr.zmp[2 * k], arr.zmp[2 * k + 1], 0.004);
    place(zmpRefDot, arr.zmp_ref[2 * k], arr.zmp_ref[2 * k + 1], 0.004);
    place(dcmDot, arr.dcm[2 * k], arr.dcm[2 * k + 1], 0.004);
    const c = [arr.com[3 * k], arr.com[3 * k + 1], arr.com[3 * k + 2]];
    place(comDot, c[0], c[1], c[2]);
    place(comFoot, c[0], c[1], 0.003);
    const drop = comDrop.geometry.attributes.position;
    drop.setXYZ(0, c[0], c[1], c[2]);
    drop.setXYZ(1, c[0], c[1], 0.0);
    drop.needsUpdate = true;
    for (let side = 0; side < 2; side++) {
      const f = arr.force[2 * k + side];
      const x = arr.cop[4 * k + 2 * side], y = arr.cop[4 * k + 2 * side + 1];
      const a = arrows[side];
      a.visible = finite(f, x, y) && f > 1.0;
      if (a.visible) {
        a.position.set(x, y, 0.0);
        a.setLength(Math.max(0.05, f * forceScale), 0.04, 0.025);
      }
    }
    for (const l of landed) l.line.visible = T[k] >= l.t - 1e-6;
    if (pushArrow) {
      const t = T[k], p = D.push, i = 3 * (k * B + pushBody);
      pushArrow.visible = t >= p.start_s - 1e-6 && t <= p.start_s + p.duration_s + 1e-6;
      const pos = bodyPos();
      pushArrow.position.set(pos[i], pos[i + 1], pos[i + 2]);
    }
  }
  function place(m, x, y, z) {
    m.visible = finite(x, y, z);
    if (m.visible) m.position.set(x, y, z);
  }

  // --- camera -------------------------------------------------------------------------
  // MeshCat turns its scene -90 deg about x (three.js is y up) and its camera back: in the
  // camera's frame, world (x, y, z) is (x, z, -y).
  const toCamera = (x, y, z) => new THREE.Vector3(x, z, -y);
  function frameCamera() {
    let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
    for (let k = 0; k < planCom.length / 3; k++) {
      for (let j = 0; j < 2; j++) {
        const v = planCom[3 * k + j];
        if (Number.isFinite(v)) { lo[j] = Math.min(lo[j], v); hi[j] = Math.max(hi[j], v); }
      }
    }
    const mid = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2];
    const extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], 0);
    const d = Math.max(3.3 * D.com_height, 1.2 * extent);
    const dir = new THREE.Vector3(0.3, -1.0, 0.32).normalize();
    viewer.controls.target.copy(toCamera(mid[0], mid[1], 0.6 * D.com_height));
    viewer.camera.position.copy(toCamera(mid[0] + d * dir.x, mid[1] + d * dir.y,
                                         0.6 * D.com_height + d * dir.z));
    viewer.controls.update();
    viewer.set_dirty();
  }
  frameCamera();

  // --- plots --------------------------------------------------------------------------
  const plots = document.getElementById("plots");
  const S = D.series;

  // The plots of the time series, linked to the time cursor (none in a live view).
  function makePlots() {
    if (!S) {
      document.body.classList.add("live");
      return () => {};
    }
    const ST = f32(S.t), rows = S.rows.length;
    const colors = ["#1f77b4", "#9467bd", "#22b14c", "#d62728", "#22b14c", "#d62728",
                    "#555555", "#1f77b4", "#17becf"];
    const axis = (r) => (r === rows - 1 ? "" : String(rows - r));  // the bottom row has 'y'
    const traces = S.traces.map((tr, i) => ({
      x: ST, y: f32(tr.y), name: tr.name, type: "scatter", mode: "lines",
      xaxis: "x", yaxis: "y" + axis(tr.row),
      line: { width: 1.2, color: colors[i % colors.length],
              dash: tr.name.endsWith("planned") ? "dash" : "solid" },
      hovertemplate: "%{y:.4g}<extra>" + tr.name + "</extra>",
    }));
    const layout = {
      margin: { l: 62, r: 12, t: 64, b: 36 }, showlegend: true,
      legend: { orientation: "h", x: 0, y: 1.0, yanchor: "bottom", font: { size: 10 } },
      xaxis: { title: { text: "time [s]" }, range: [ST[0], ST[ST.length - 1]] },
      shapes: [{ type: "line", xref: "x", yref: "paper", x0: 0, x1: 0, y0: 0, y1: 1,
                 line: { color: D.color, width: 2 } }],
      hovermode: "x",
    };
    const gap = 0.035, h = (1 - gap * (rows - 1)) / rows;
    for (let r = 0; r < rows; r++) {
      const lo = (rows - 1 - r) * (h + gap);
      layout["yaxis" + axis(r)] = { domain: [lo, lo + h], zeroline: false,
                                    title: { text: S.rows[r], font: { size: 11 } } };
    }
    if (D.fall_time !== null) {
      layout.shapes.push({ type: "line", xref: "x", yref: "paper", x0: D.fall_time,
                           x1: D.fall_time, y0: 0, y1: 1,
                           line: { color: "#b00020", dash: "dot" } });
    }
    Plotly.newPlot(plots, traces, layout, { responsive: true, displaylogo: false });
    plots.on("plotly_click", (ev) => { if (ev.points.length) setTime(ev.points[0].x); });
    return (t) => Plotly.relayout(plots, { "shapes[0].x0": t, "shapes[0].x1": t });
  }
  const moveCursor = makePlots();

  // --- legend, controls, time ---------------------------------------------------------
  const legend = [["robot", parseInt(D.color.slice(1), 16)], ["plan (ghost)", COLORS.ghost],
                  ["ZMP measured", COLORS.zmp], ["ZMP planned", COLORS.zmpRef],
                  ["CoM, ground point", COLORS.com], ["DCM", COLORS.dcm],
                  ["normal force", COLORS.force], ["support polygon", COLORS.polygon],
                  ["footstep planned", COLORS.planned], ["footstep landed", COLORS.landed]];
  document.getElementById("legend").innerHTML = legend.map(
    ([name, c]) => `<div><i style="background:${hex(c)}"></i>${name}</div>`).join("");
  const slider = document.getElementById("slider");
  const clock = document.getElementById("clock");
  const status = document.getElementById("status");
  const playButton = document.getElementById("play");
  const speed = document.getElementById("speed");
  const follow = document.getElementById("follow");
  let t0 = 0, t1 = 0;
  function span() {
    t0 = F ? T[0] : 0;
    t1 = F ? T[F - 1] : 0;
    slider.min = t0;
    slider.max = t1;
  }
  span();

  let now = t0, frame = -1, playing = false, lastCursor = 0, lastWall = 0;

  function frameAt(t) {
    let lo = 0, hi = F - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (T[mid] <= t + 1e-6) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  function showFrame(k) {
    const pos = bodyPos();
    if (follow.checked && frame >= 0) {
      const a = 3 * (frame * B), b = 3 * (k * B);
      const shift = toCamera(pos[b] - pos[a], pos[b + 1] - pos[a + 1], 0);
      viewer.controls.target.add(shift);
      viewer.camera.position.add(shift);
    }
    frame = k;
    poseRobot(robot, k);
    if (ghost) poseGhost(ghost, k);
    drawOverlays(k);
    const support = store.support;
    const phase = support ? ["double support", "left support", "right support"][support[k]] : "";
    const fell = D.fall_time !== null && T[k] >= D.fall_time - 1e-6;
    const edge = arr.margin[k] <= D.edge_band_m;
    status.className = fell ? "fell" : edge ? "edge" : "";
    status.textContent = fell ? "FELL" + (D.fall_reason ? ": " + D.fall_reason : "")
      : D.live ? "live" : phase + (edge ? ", ZMP on the polygon's edge" : "");
    viewer.set_dirty();
  }

  function setTime(t, fromSlider) {
    if (!F) return;
    now = Math.min(Math.max(t, t0), t1);
    const k = frameAt(now);
    if (k !== frame) showFrame(k);
    if (!fromSlider) slider.value = now;
    clock.textContent = now.toFixed(3) + " s";
    const wall = performance.now();
    if (!playing || wall - lastCursor > 66) {
      lastCursor = wall;
      moveCursor(now);
    }
  }

  function play(on) {
    playing = on;
    playButton.innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
    if (on && now >= t1 && !D.live) setTime(t0);
    lastWall = performance.now();
    if (!on) setTime(now);
  }
  function tick(wall) {
    if (playing) {
      const t = now + (wall - lastWall) / 1000 * parseFloat(speed.value);
      lastWall = wall;
      setTime(t);
      if (t >= t1 && !D.live) play(false);
    }
    requestAnimationFrame(tick);
  }
  slider.addEventListener("input", () => setTime(parseFloat(slider.value), true));
  playButton.addEventListener("click", () => play(!playing));
  document.getElementById("ghost").disabled = !ghost;
  document.getElementById("ghost").addEventListener("change", (e) => {
    if (ghost) ghost.root.visible = e.target.checked;
    viewer.set_dirty();
  });
  document.getElementById("overlays").addEventListener("change", (e) => {
    overlay.visible = e.target.checked;
    viewer.set_dirty();
  });
  document.addEventListener("keydown", (e) => {
    if (e.target === slider || e.target.tagName === "SELECT") return;
    if (e.code === "Space") { play(!playing); e.preventDefault(); }
    if (e.code === "ArrowRight") setTime(T[Math.min(frame + 1, F - 1)]);
    if (e.code === "ArrowLeft") setTime(T[Math.max(frame - 1, 0)]);
  });

  // A live view: the frames so far, polled from the server that runs the simulation; the
  // view keeps to the newest frame while "play" is on, and links the whole replay at the end.
  function poll() {
    fetch("frames?from=" + F).then((r) => r.json()).then((block) => {
      if (block.t) {
        const atEdge = frame === F - 1;
        load(block);
        span();
        if (atEdge || frame < 0) setTime(t1);
      }
      if (block.done) {
        status.innerHTML = 'walk done: <a href="replay">its replay</a>';
        return;
      }
      setTimeout(poll, 200);
    }).catch(() => setTimeout(poll, 1000));
  }
  if (D.live) {
    play(true);
    poll();
  } else {
    setTime(t0);
  }
  requestAnimationFrame(tick);

  // For tests and scripts: the replay's state and the screen position of a world point.
  window.ezrReplay = {
    frames: () => F, samples: S ? S.samples : 0, duration: () => t1 - t0, color: D.color,
    time: () => now, frame: () => frame, setTime: (t) => setTime(t), play,
    frameTimes: () => Array.from(T),
    project: (p) => {
      viewer.render();
      const v = new THREE.Vector3(p[0], p[1], p[2]).applyMatrix4(viewer.scene.matrixWorld)
        .project(viewer.camera);
      const r = viewer.renderer.domElement.getBoundingClientRect();
      return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
    },
    overlayState: () => ({ polygon: polygonEdge.geometry.drawRange.count >= 3,
                           zmp: zmpDot.visible }),
    bodyPosition: (k, b) => Array.from(bodyPos().slice(3 * (k * B + b), 3 * (k * B + b) + 3)),
    ready: true,
  };
})();
