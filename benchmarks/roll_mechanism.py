"""What sets the support sole rocking in single support, and an experiment that removes it.

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/roll_mechanism.py`` (about 75 s on one
core). The default MARI-3 walk, 10 steps, ideal profile, open loop (no stabilizer), ``zero``,
``euler`` and ``multibody``. Lateral quantities are in CoP units: the stance sole's roll
times the fitted slope of the lateral CoP on it (about −8 m/rad), inward of the stance sole
positive. It prints, as markdown tables:

1. The rocking mode: the robot's inertia ``J`` about the support sole's x axis, ``m g h``,
   the rotational stiffness ``K`` the CoP's slope implies and the formula's
   ``ω = √((K − m g h)/J)``, against the free response measured in the walk: a roll rate
   given to the whole robot (``qvel``) 20 ms into a single support, the difference from
   the unperturbed run fitted with a damped sinusoid (``ω``, damping ratio, ``R²``).
2. Per mode and gait lever (medians over the steady steps): the CoP sweep, the sweep the
   stance sole's roll accounts for, the range of the plan's own whole-robot lateral ZMP
   (MuJoCo inverse dynamics of the planned motion; constant only for ``multibody``), the
   sweep the measured rocking mode predicts from the entry state (5 ms after lift-off:
   offset ``c0`` from the roll the plan's whole-robot ZMP needs, rate ``ċ0``), forced by
   that ZMP, and forced only (entered at rest at equilibrium), the shape's ``R²``; and what
   the double support ends with: the leaving foot's load at the planned start of single
   support and its rate over the last 10 ms, the stance foot's own lateral CoP just before
   lift-off, the touchdown's advance on the plan, and the largest swing-foot force inside
   the single supports (the swing foot striking the floor, which the CoP metric counts).
3. The removing experiment: 6 ms into each single support the whole robot is turned
   rigidly about the stance sole's x axis (``qpos``/``qvel``; nothing else touched): its
   roll rate zeroed, its roll and rate set to the single support's equilibrium on the soft
   contact, or to a rigid contact's (flat and still); and the entry state met there, as is
   and after a quiet single support (in the equilibrium run, before each reset).
4. A roll rate given to the robot in a double support (``euler``): what reaches lift-off.
5. Plan changes tried on the entry state: the swing foot landing on time (raised by its
   measured depth under the plan, released with its load share), the feet planned at their
   contact sink times their load share, and that with each ankle pre-rolled to its single
   support's equilibrium roll times its load share.
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np

import ezr
from ezr.pipeline import add_joints, plan_pattern, support_labels
from ezr.provenance import print_provenance
from ezr.robots.model import load_model
from ezr.robots.multibody import multibody_zmp
from ezr.sim.simulate import simulate

MODES = ("zero", "euler", "multibody")
LEVERS = {
    "default": {},
    "double support 0.4 s": {"double_support_s": 0.4},
    "step width 0.20 m": {"step_width_m": 0.20},
    "foot height 0.02 m": {"foot_height_m": 0.02},
    "stepping in place": {"stride_m": 0.0},
    "ZMP on the sole centre (zmp_y 0)": {"zmp_y_m": 0.0},
    "zmp_y 0, double support 0.4 s": {"zmp_y_m": 0.0, "double_support_s": 0.4},
}
#: The injected roll rate [rad/s] (small: the response is linear).
KICK = 0.02
SCENE = load_model()
BARE = load_model(scene=False)


def plan(mode: str, gait: dict | None = None):  # type: ignore[no-untyped-def]
    gait = {"steps": 10, **(gait or {})}
    return plan_pattern(ezr.Config().replace(planner={"iamr_mode": mode}, gait=gait))


def _site(data: mujoco.MjData, foot: int):  # type: ignore[no-untyped-def]
    return data.site("left_sole" if foot == 1 else "right_sole")


def sole_roll(result, foot: int | None = None) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(M,) the frame foot's (or ``foot``'s) sole roll on the floor, world x [rad]."""
    data = mujoco.MjData(SCENE)
    out = np.zeros(len(result.t))
    for i in range(len(result.t)):
        data.qpos[:] = result.qpos[i]
        mujoco.mj_kinematics(SCENE, data)
        r = _site(data, int(result.frame_foot[i]) if foot is None else foot).xmat.reshape(3, 3)
        out[i] = np.arctan2(r[2, 1], r[2, 2])
    return out


def turn(data: mujoco.MjData, foot: int, angle: float = 0.0, rate: float = 0.0) -> None:
    """Turn the whole robot rigidly about ``foot``'s sole x axis: ``angle`` and ``rate`` added."""
    mujoco.mj_kinematics(SCENE, data)
    site = _site(data, foot)
    pivot, axis = site.xpos.copy(), site.xmat.reshape(3, 3)[:, 0].copy()
    if angle:
        rq, rm, nq = np.zeros(4), np.zeros(9), np.zeros(4)
        mujoco.mju_axisAngle2Quat(rq, axis, angle)
        mujoco.mju_quat2Mat(rm, rq)
        data.qpos[0:3] = pivot + rm.reshape(3, 3) @ (data.qpos[0:3] - pivot)
        mujoco.mju_mulQuat(nq, rq, data.qpos[3:7].copy())
        data.qpos[3:7] = nq / np.linalg.norm(nq)
    if rate:
        rm = np.zeros(9)
        mujoco.mju_quat2Mat(rm, data.qpos[3:7].copy())
        data.qvel[0:3] += np.cross(axis * rate, data.qpos[0:3] - pivot)
        data.qvel[3:6] += rm.reshape(3, 3).T @ (axis * rate)


def sole_state(data: mujoco.MjData, foot: int) -> tuple[float, float]:
    """``foot``'s sole roll [rad] and roll rate [rad/s] about its x axis, now."""
    mujoco.mj_forward(SCENE, data)
    site = _site(data, foot)
    r = site.xmat.reshape(3, 3)
    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(SCENE, data, mujoco.mjtObj.mjOBJ_SITE, site.id, velocity, 0)
    return float(np.arctan2(r[2, 1], r[2, 2])), float(velocity[:3] @ r[:, 0])


def _windows(result) -> list[tuple[float, float, int, np.ndarray]]:  # type: ignore[no-untyped-def]
    """The steady single supports and their inner samples (20 ms in from each end)."""
    return [(t0, t1, f, (result.t > t0 + 0.02) & (result.t < t1 - 0.02))
            for t0, t1, f in result.single_support_intervals()[2:-2]]  # fmt: skip


def contact_fit(result, roll: np.ndarray) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """The lateral CoP (support frame) on the sole's roll in single support: slope, offset."""
    inner = np.any([w for *_, w in _windows(result)], axis=0)
    inner &= np.isfinite(result.zmp_support[:, 1])  # an instant airborne: no CoP
    slope, offset = np.polyfit(roll[inner], result.zmp_support[inner, 1], 1)
    return float(slope), float(offset)


def _damped_fit(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """``y ≈ e^{−σt}(A cos ω t + B sin ω t)``: ω [rad/s], σ [1/s], R² (a grid search)."""
    best = (np.inf, 0.0, 0.0)
    for omega in np.linspace(5.0, 40.0, 351):
        for sigma in np.linspace(0.0, 15.0, 61):
            x = np.exp(-sigma * t)[:, None] * np.column_stack(
                [np.cos(omega * t), np.sin(omega * t)]
            )
            coef = np.linalg.lstsq(x, y, rcond=None)[0]
            err = float(np.sum((x @ coef - y) ** 2))
            if err < best[0]:
                best = (err, omega, sigma)
    return best[1], best[2], 1.0 - best[0] / float(np.sum(y**2))


def kicked(pattern, at: float, foot: int, rate: float = KICK):  # type: ignore[no-untyped-def]
    """The run with ``rate`` added to the whole robot's roll about ``foot``'s sole at ``at``."""
    pending = [at]

    def watch(data: mujoco.MjData, t: float) -> None:
        if pending and t >= pending[0] - 1e-9:
            pending.pop()
            turn(data, foot, rate=rate)

    return simulate(pattern, watch=watch)


def rocking_mode() -> tuple[float, float]:
    """Print the formula's rocking frequency and the measured free response; ω, σ measured."""
    pattern = plan("euler")
    base = simulate(pattern)
    slope, _ = contact_fit(base, sole_roll(base))
    t0, t1, foot = base.single_support_intervals()[4]
    data = mujoco.MjData(SCENE)
    data.qpos[:] = base.qpos[np.searchsorted(base.t, 0.5 * (t0 + t1))]
    mujoco.mj_forward(SCENE, data)
    site = _site(data, foot)
    axis = site.xmat.reshape(3, 3)[:, 0]
    inertia, mass = 0.0, float(np.sum(SCENE.body_mass))
    for b in range(1, SCENE.nbody):
        rb = data.ximat[b].reshape(3, 3)
        arm = data.xipos[b] - site.xpos
        arm -= axis * (axis @ arm)
        inertia += axis @ rb @ np.diag(SCENE.body_inertia[b]) @ rb.T @ axis
        inertia += SCENE.body_mass[b] * float(arm @ arm)
    height = float((data.subtree_com[1] - site.xpos) @ site.xmat.reshape(3, 3)[:, 2])
    mgh = mass * 9.81 * height
    stiffness = -slope * mass * 9.81
    print("| J [kg·m²] | m h² | m g h [N·m/rad] | K = −slope·m g [N·m/rad] | ω formula [rad/s] |"
          "\n|---|---|---|---|---|")  # fmt: skip
    print(f"| {inertia:.1f} | {mass * height**2:.1f} | {mgh:.0f} | {stiffness:.0f} | "
          f"{np.sqrt((stiffness - mgh) / inertia):.1f} |")  # fmt: skip
    print("\n| free response (euler, kick 20 ms into single support) | ω [rad/s] | damping "
          "ratio | R² | period [s] |\n|---|---|---|---|---|")  # fmt: skip
    fits = []
    for k in (4, 5):
        t0, t1, foot = base.single_support_intervals()[k]
        run = kicked(pattern, t0 + 0.02, foot)
        sel = (base.t >= t0 + 0.02) & (base.t <= t1)
        diff = (sole_roll(run, foot) - sole_roll(base, foot))[sel]
        omega, sigma, r2 = _damped_fit(base.t[sel] - t0 - 0.02, diff)
        fits.append((omega, sigma))
        natural = np.hypot(omega, sigma)
        print(f"| single support {k} | {omega:.1f} | {sigma / natural:.2f} | {r2:.3f} | "
              f"{2 * np.pi / omega:.2f} |")  # fmt: skip
    omega, sigma = np.mean(fits, axis=0)
    return float(omega), float(sigma)


def _lift_off(result, t0: float, foot: int) -> int:  # type: ignore[no-untyped-def]
    """The sample at which the leaving foot's load falls under 1 N, near ``t0``."""
    leaving = result.grf_right if foot == 1 else result.grf_left
    i = np.searchsorted(result.t, t0 - 0.05)
    off = np.flatnonzero(leaving[i : i + 150] < 1.0)
    return int(i + (off[0] if off.size else 55))


def _touchdown(result, t1: float, foot: int) -> float:  # type: ignore[no-untyped-def]
    """The landing foot's first contact minus the plan's end of single support [s]."""
    landing = result.grf_right if foot == 1 else result.grf_left
    i = np.searchsorted(result.t, t1 - 0.1)
    on = np.flatnonzero(landing[i : i + 200] > 1.0)
    return float(result.t[i + on[0]] - t1) if on.size else np.nan


def planned_zmp(pattern, result) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(M,) the planned motion's whole-robot lateral ZMP (inverse dynamics), support frame."""
    labels = support_labels(pattern.support)
    z = multibody_zmp(BARE, pattern.t, pattern.q, pattern.base_pos, pattern.base_quat,
                      pattern.foot_left, pattern.foot_right, labels)  # fmt: skip
    return np.interp(result.t, pattern.t, z.zmp_support[:, 1])


def oscillate(x_eq: np.ndarray, x0: float, v0: float, omega: float, sigma: float) -> np.ndarray:
    """The rocking mode ``ẍ = −ω₀² (x − x_eq(t)) − 2σ ẋ`` from ``x0, v0``, 1 ms steps."""
    out = np.empty_like(x_eq)
    x, v, w2 = x0, v0, omega**2 + sigma**2
    for k in range(len(x_eq)):
        out[k] = x
        v += 1e-3 * (-w2 * (x - x_eq[k]) - 2.0 * sigma * v)
        x += 1e-3 * v
    return out


def entry_states(result, pattern, omega: float, sigma: float) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """Medians over the steady steps: the sweeps, the rocking mode's prediction from the
    entry state (5 ms after lift-off), and what the double support ends with."""
    roll = sole_roll(result)
    rate = np.gradient(roll, result.t)
    slope, offset = contact_fit(result, roll)
    x_eq = (planned_zmp(pattern, result) - offset) / slope  # the roll the plan's ZMP needs
    cop = result.zmp_support[:, 1]
    rows = []
    for t0, t1, foot, inner in _windows(result):
        inward = 1.0 if foot == 2 else -1.0
        i = _lift_off(result, t0, foot) + 5
        j = np.searchsorted(result.t, t1)
        both = oscillate(x_eq[i:j], roll[i], rate[i], omega, sigma)
        forced = oscillate(x_eq[i:j], x_eq[i], 0.0, omega, sigma)
        inside = inner[i:j]
        leaving = result.grf_right if foot == 1 else result.grf_left
        k0 = np.searchsorted(result.t, t0)
        own = result.zmp_right if foot == 2 else result.zmp_left
        sole = result.sole_right if foot == 2 else result.sole_left
        measured = roll[i:j][inside]
        rows.append([np.nanmax(cop[inner]) - np.nanmin(cop[inner]), -slope * np.ptp(roll[inner]),
                     np.ptp(x_eq[inner]) * -slope, -slope * np.ptp(both[inside]),
                     -slope * np.ptp(forced[inside]),
                     1.0 - np.var(measured - both[inside]) / np.var(measured),
                     -inward * slope * (roll[i] - x_eq[i]), -inward * slope * rate[i],
                     leaving[k0], (leaving[k0] - leaving[k0 - 10]) / 0.01,
                     inward * (own[i - 6, 1] - sole[i - 6, 1]), _touchdown(result, t1, foot),
                     leaving[inner].max(), np.isnan(cop[inner]).sum()])  # fmt: skip
    keys = ("sweep", "roll_sweep", "plan_zmp", "predicted", "forced", "r2", "c0", "c0_rate",
            "f_leave", "f_rate", "own_cop", "touchdown", "swing_force", "airborne")  # fmt: skip
    return dict(zip(keys, np.nanmedian(np.array(rows), axis=0), strict=True))


def prediction_table(omega: float, sigma: float, levers: dict | None = None) -> None:
    print("\n| walk | mode | CoP sweep [mm] | from the sole's roll [mm] | the plan's own "
          "whole-robot ZMP, range [mm] | rocking mode from the entry state, forced by it [mm] | "
          "forced only [mm] | shape R² | entry c0 [mm], ċ0 [mm/s] | leaving foot at t0 [N], "
          "rate [N/s] | stance foot's own CoP at lift-off [mm] | touchdown − plan [ms] | "
          "swing foot's largest force in single support [N] |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")  # fmt: skip
    for label, gait in (levers or LEVERS).items():
        for mode in MODES:
            pattern = plan(mode, gait)
            e = {
                k: v * (1e3 if k in MM else 1.0)
                for k, v in entry_states(simulate(pattern), pattern, omega, sigma).items()
            }
            print(f"| {label} | {mode} | {e['sweep']:.0f} | {e['roll_sweep']:.0f} | "
                  f"{e['plan_zmp']:.0f} | {e['predicted']:.0f} | {e['forced']:.0f} | "
                  f"{e['r2']:.2f} | {e['c0']:+.0f}, {e['c0_rate']:+.0f} | {e['f_leave']:.0f}, "
                  f"{e['f_rate']:.0f} | {e['own_cop']:+.0f} | {e['touchdown']:+.0f} | "
                  f"{e['swing_force']:.0f} |", flush=True)  # fmt: skip


#: The entries printed in mm (mm/s, ms).
MM = ("sweep", "roll_sweep", "plan_zmp", "predicted", "forced", "c0", "c0_rate", "own_cop",
      "touchdown")  # fmt: skip


def reset_at_lift_off(pattern, base, variant: str):  # type: ignore[no-untyped-def]
    """The run with the robot turned at each lift-off (planned start + 6 ms); the states met."""
    slope, offset = contact_fit(base, sole_roll(base))
    todo = [(t0 + 0.006, f, (np.median(base.zmp_ref_support[w, 1]) - offset) / slope)
            for t0, _, f, w in [(a, b, c, (base.t > a + .02) & (base.t < b - .02))
                                for a, b, c in base.single_support_intervals()]]  # fmt: skip
    met: list[tuple[float, float]] = []

    def watch(data: mujoco.MjData, t: float) -> None:
        if todo and t >= todo[0][0] - 1e-9:
            _, foot, equilibrium = todo.pop(0)
            roll, rate = sole_state(data, foot)
            inward = 1.0 if foot == 2 else -1.0
            met.append((-inward * slope * (roll - equilibrium), -inward * slope * rate))
            if variant != "none":  # "none": the states met, nothing turned
                target = {"rate": roll, "equilibrium": equilibrium, "rigid": 0.0}[variant]
                turn(data, foot, angle=target - roll, rate=-rate)

    return simulate(pattern, watch=watch), np.median(np.abs(met[3:-2]), axis=0)


def removal() -> None:
    print("\n| mode | CoP sweep [mm]: as is | rate zeroed at lift-off | roll and rate at the "
          "soft contact's equilibrium | flat and still (rigid contact) | state met 6 ms into "
          "single support (≈ lift-off), from the equilibrium, |c0| [mm], |ċ0| [mm/s]: as "
          "is | the same after a quiet single support (the equilibrium run) |\n"
          "|---|---|---|---|---|---|---|")  # fmt: skip
    for mode in MODES:
        pattern = plan(mode)
        base = simulate(pattern)
        sweeps, met = [], {}
        for variant in ("none", "rate", "equilibrium", "rigid"):
            run, met[variant] = reset_at_lift_off(pattern, base, variant)
            sweeps.append(run.metrics()["cop_sweep_lateral_m"])
        print(f"| {mode} | " + " | ".join(f"{s * 1e3:.0f}" for s in sweeps) + " | " +
              " | ".join(f"{m[0] * 1e3:.0f}, {m[1] * 1e3:.0f}"
                         for m in (met["none"], met["equilibrium"])) + " |",
              flush=True)  # fmt: skip


def double_support_kicks() -> None:
    """A roll rate added in the double support before single support 5 (euler): at lift-off."""
    print(
        "\n| euler: roll rate kick in the double support | kick [rad/s] | roll rate it "
        "leaves 5 ms after lift-off [rad/s] | its sole roll's change there [mrad] | next "
        "single support's sweep from the sole's roll, change [mm] |\n|---|---|---|---|---|"
    )
    pattern = plan("euler")
    base = simulate(pattern)
    roll0 = sole_roll(base)
    slope, _ = contact_fit(base, roll0)
    t0, t1, foot = base.single_support_intervals()[5]
    inner = (base.t > t0 + 0.02) & (base.t < t1 - 0.02)
    for before in (0.17, 0.12, 0.08, 0.04):
        run = kicked(pattern, t0 - before, foot)
        roll = sole_roll(run)
        diff = roll - roll0
        i = _lift_off(base, t0, foot) + 5
        rate = np.gradient(diff, base.t)[i]
        sweep = -slope * (np.ptp(roll[inner]) - np.ptp(roll0[inner]))
        print(f"| {before * 1e3:.0f} ms before the planned lift-off | {KICK} | {rate:+.4f} | "
              f"{diff[i] * 1e3:+.2f} | {sweep * 1e3:+.1f} |", flush=True)  # fmt: skip


def load_shares(pattern) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The planned share of the weight on each foot: the ZMP's place between them."""
    left, right, zmp = pattern.foot_left[:, 1], pattern.foot_right[:, 1], pattern.zmp_ref[:, 1]
    share = np.clip((zmp - right) / (left - right), 0.0, 1.0)
    share = np.where(pattern.support == 1, 1.0, np.where(pattern.support == 2, 0.0, share))
    return share, 1.0 - share


def landing_on_time(pattern, lowering: float):  # type: ignore[no-untyped-def]
    """The swing foot raised by ``lowering`` over its last 0.1 s, lowered back with its load."""
    shares = load_shares(pattern)
    feet = [pattern.foot_left.copy(), pattern.foot_right.copy()]
    phases = pattern.phases
    for n, phase in enumerate(phases[:-1]):
        if phase["kind"] != "single":
            continue
        swing = 1 if phase["support"] == "left" else 0  # index of the swinging foot
        t1, t2 = phase["t_end"], phases[n + 1]["t_end"]
        ramp = np.clip((pattern.t - (t1 - 0.1)) / 0.1, 0.0, 1.0) * (pattern.t <= t1)
        ds = (pattern.t > t1) & (pattern.t <= t2)
        ramp[ds] = 1.0 - shares[swing][ds]
        feet[swing][:, 2] += lowering * ramp
    moved = dataclasses.replace(pattern, foot_left=feet[0], foot_right=feet[1])
    return add_joints(moved, BARE)


def compliant_plan(pattern, tilt: dict[int, float] | None, sink: float):  # type: ignore[no-untyped-def]
    """Each foot planned ``sink`` × its load share into the floor, its ankle rolled by
    ``tilt[foot]`` × its share (the single support's equilibrium roll on the soft sole)."""
    shares = load_shares(pattern)
    left, right = pattern.foot_left.copy(), pattern.foot_right.copy()
    left[:, 2] -= sink * shares[0]
    right[:, 2] -= sink * shares[1]
    out = add_joints(dataclasses.replace(pattern, foot_left=left, foot_right=right), BARE)
    if tilt is None:
        return out
    q = out.q.copy()
    names = list(out.joint_names)
    q[:, names.index("left_ankle_roll")] += shares[0] * tilt[1]
    q[:, names.index("right_ankle_roll")] += shares[1] * tilt[2]
    return dataclasses.replace(out, q=q)


def _lowering_and_sink(base, pattern) -> tuple[float, float, dict[int, float]]:  # type: ignore[no-untyped-def]
    """The swing sole's depth under its plan 40 ms before touchdown, the stance sole's sink
    and each foot's equilibrium roll in single support."""
    roll = sole_roll(base)
    slope, offset = contact_fit(base, roll)
    low, sink, tilt = [], [], {1: [], 2: []}
    for _, t1, foot, inner in _windows(base):
        i = np.searchsorted(base.t, t1 - 0.04)
        j = np.searchsorted(pattern.t, t1 - 0.04)
        swing, planned = ((base.sole_right, pattern.foot_right) if foot == 1 else
                          (base.sole_left, pattern.foot_left))  # fmt: skip
        stance = base.sole_left if foot == 1 else base.sole_right
        low.append(planned[j, 2] - swing[i, 2])
        sink.append(-np.median(stance[inner, 2]))
        tilt[foot].append((np.median(base.zmp_ref_support[inner, 1]) - offset) / slope)
    return (
        float(np.median(low)),
        float(np.median(sink)),
        {k: float(np.median(v)) for k, v in tilt.items()},
    )


def _plan_cases(mode: str, gait: dict) -> list[tuple[str, object]]:
    """The plan as is and as changed, each with its label."""
    pattern = plan(mode, gait)
    low, sink, tilt = _lowering_and_sink(simulate(pattern), pattern)
    tag = ", double support 0.4 s" if gait else ""
    cases = [(f"as planned{tag}", pattern)]
    if not gait:
        cases += [(f"landing on time (raised {low * 1e3:.1f} mm)", landing_on_time(pattern, low)),
                  (f"feet at their sink ({sink * 1e3:.2f} mm)",
                   compliant_plan(pattern, None, sink))]  # fmt: skip
    return [*cases, (f"sink and ankles pre-rolled{tag}", compliant_plan(pattern, tilt, sink))]


def plan_changes(omega: float, sigma: float) -> None:
    print("\n| mode | plan | CoP sweep [mm] | from the sole's roll [mm] | entry c0 [mm], ċ0 "
          "[mm/s] | stance foot's own CoP at lift-off [mm] | leaving foot at t0 [N] | "
          "touchdown − plan [ms] | airborne in a single support [ms] |\n"
          "|---|---|---|---|---|---|---|---|---|")  # fmt: skip
    for mode in MODES:
        for gait in ({}, {"double_support_s": 0.4}):
            for label, changed in _plan_cases(mode, gait):
                run = simulate(changed)
                if run.fell:
                    print(f"| {mode} | {label} | fell at {run.fall_time:.2f} s | | | | | | |")
                    continue
                e = {
                    k: v * (1e3 if k in MM else 1.0)
                    for k, v in entry_states(run, changed, omega, sigma).items()
                }
                print(f"| {mode} | {label} | {e['sweep']:.0f} | {e['roll_sweep']:.0f} | "
                      f"{e['c0']:+.0f}, {e['c0_rate']:+.0f} | {e['own_cop']:+.0f} | "
                      f"{e['f_leave']:.0f} | {e['touchdown']:+.0f} | {e['airborne']:.0f} |",
                      flush=True)  # fmt: skip


def main() -> None:
    start = time.perf_counter()
    print_provenance()
    omega, sigma = rocking_mode()
    prediction_table(omega, sigma)
    removal()
    double_support_kicks()
    plan_changes(omega, sigma)
    print(f"\nwall time {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
