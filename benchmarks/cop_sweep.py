"""What sweeps the CoP across the support sole in single support: the sole rolling on its contact.

Run: ``.venv/bin/python benchmarks/cop_sweep.py``. The default MARI-3 walk, 10 steps,
ideal profile, open loop and with the DCM stabilizer, in ``zero``, ``euler`` and
``multibody``. Per run it prints:

* the CoP's sweep across and along the sole (``cop_sweep_*``, :mod:`ezr.sim.sway`);
* the measured CoP against the ZMP of the *measured* motion (MuJoCo inverse dynamics of
  the simulated ``qpos``, :func:`ezr.robots.multibody.multibody_zmp`), RMS: whether the
  sweep is in the motion or in the sensing;
* the joints' largest departure from the plan (open loop the servos' tracking error;
  with the stabilizer its corrections too);
* the support sole's roll on the floor (its range within each steady single support, the
  median over them) and
  a least-squares fit of the lateral CoP (support frame) on it: its slope, ``R²`` and the
  contact's rotational stiffness ``K = −slope · m g`` the slope implies;
* the measured motion's lateral ZMP against the planned motion's, term by term
  (``Y = y − z F_y / F_z + L̇x / F_z``): the CoM's position, its acceleration and the
  angular momentum rate, RMS; and the CoM's largest departure from its plan in the
  support sole's frame.

Then the levers tried on the open-loop sweep (:func:`levers`): the contact's damping at
its stiffness (MuJoCo's direct ``solref = (−k, −b)``), a 4× stiffer contact, stiffer
servos, and the gait: a slower weight transfer, the swing foot's height, no stride, a
wider step. Last, per mode, how the robot enters each single support: the pelvis's roll
rate and the CoM's lateral velocity off the plan, 5 ms in (the mean over the steady steps).
"""

from __future__ import annotations

import mujoco
import numpy as np

import ezr
from ezr.control.dcm import DcmStabilizer
from ezr.params import StabilizerParams
from ezr.pipeline import plan_pattern
from ezr.provenance import print_provenance
from ezr.robots.model import load_model
from ezr.robots.multibody import multibody_zmp
from ezr.sim.simulate import simulate

MODES = ("zero", "euler", "multibody")


def _support_sole_roll(result, model) -> np.ndarray:  # type: ignore[no-untyped-def]
    """(M,) the planned support sole's roll on the floor [rad], NaN in double support."""
    data = mujoco.MjData(model)
    roll = np.full(len(result.t), np.nan)
    for i in np.flatnonzero(result.support != 0):
        data.qpos[:] = result.qpos[i]
        mujoco.mj_kinematics(model, data)
        site = "left_sole" if result.support[i] == 1 else "right_sole"
        r = data.site(site).xmat.reshape(3, 3)
        roll[i] = np.arctan2(r[2, 1], r[2, 2])
    return roll


def _inner_single_support(result, margin: float = 0.02) -> np.ndarray:  # type: ignore[no-untyped-def]
    steady = result.steady_mask(2)
    inner = np.zeros(len(result.t), dtype=bool)
    for t0, t1, _ in result.single_support_intervals():
        inner |= (result.t > t0 + margin) & (result.t < t1 - margin)
    return inner & steady


def _lateral_terms(z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The lateral ZMP's terms: the CoM's position, its acceleration ``−z F_y / F_z``, L̇x."""
    fz = z.force[:, 2]
    return z.com[:, 1], -z.com[:, 2] * z.force[:, 1] / fz, z.angmom_rate[:, 0] / fz


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)) * 1e3)


def _per_step_range(result, values: np.ndarray, inner: np.ndarray) -> float:  # type: ignore[no-untyped-def]
    """The median over the steady single supports of ``values``' range within each."""
    ranges = []
    for t0, t1, _ in result.single_support_intervals():
        mine = inner & (result.t > t0) & (result.t < t1)
        if mine.any():
            ranges.append(np.ptp(values[mine]))
    return float(np.median(ranges))


def measure(mode: str, stabilized: bool) -> str:
    config = ezr.Config().replace(planner={"iamr_mode": mode}, gait={"steps": 10})
    pattern = plan_pattern(config)
    stabilizer = DcmStabilizer(StabilizerParams(type="dcm")) if stabilized else None
    result = simulate(pattern, stabilizer=stabilizer)
    metrics = result.metrics()
    scene, bare = load_model(), load_model(scene=False)
    labels = np.where(result.support == 1, "left", np.where(result.support == 2, "right", "double"))
    q = result.qpos
    motion = multibody_zmp(bare, result.t, q[:, 7:], q[:, :3], q[:, 3:7], result.sole_left,
                           result.sole_right, labels)  # fmt: skip
    inner = _inner_single_support(result)
    cop_vs_motion = np.sqrt(np.mean((result.zmp[inner] - motion.zmp[inner]) ** 2, axis=0)) * 1e3
    step = np.round(result.t / pattern.meta["dt"]).astype(int).clip(0, len(pattern.t) - 1)
    planned = multibody_zmp(bare, result.t, pattern.q[step], pattern.base_pos[step],
                            pattern.base_quat[step], result.sole_left, result.sole_right,
                            labels)  # fmt: skip
    terms = [_lateral_terms(z) for z in (motion, planned)]
    departure = "/".join(f"{_rms(terms[0][k][inner] - terms[1][k][inner]):.0f}"
                         for k in range(3))  # fmt: skip
    in_sole = np.max(np.abs(result.com_support[inner, 1] - result.com_ref_support[inner, 1]))
    tracking = np.degrees(np.max(np.abs(q[inner, 7:] - pattern.q[step[inner]])))
    roll = _support_sole_roll(result, scene)
    cop = result.zmp_support[:, 1]
    fit = np.column_stack([roll[inner], np.ones(inner.sum())])
    coef = np.linalg.lstsq(fit, cop[inner], rcond=None)[0]
    slope = float(coef[0])
    residual = cop[inner] - fit @ coef
    r2 = 1.0 - residual.var() / cop[inner].var()
    stiffness = -slope * pattern.meta["mass"] * pattern.meta["gravity"]
    sweep = (metrics["cop_sweep_lateral_m"] * 1e3, metrics["cop_sweep_sagittal_m"] * 1e3)
    return (f"| {mode} | {'dcm' if stabilized else 'none'} | {sweep[0]:.0f} / {sweep[1]:.0f} | "
            f"{cop_vs_motion[0]:.2f} / {cop_vs_motion[1]:.2f} | {tracking:.2f} | "
            f"{np.degrees(_per_step_range(result, roll, inner)):.2f} | "
            f"{slope:.2f} m/rad, R² {r2:.2f}, K {stiffness:.0f} N·m/rad | {departure} | "
            f"{in_sole * 1e3:.1f} | "
            f"{metrics['torso_roll_pp_deg']:.2f} |")  # fmt: skip


#: The contact as MuJoCo's default ``solref = (0.02, 1)`` gives it, stiffness and damping
#: written directly (``k = 1 / (0.95² · 0.02²)``, ``b = 2 / (0.95 · 0.02)``).
CONTACT_K, CONTACT_B = 2770.0, 105.0


def _sweep_with(
    mode: str, solref: tuple[float, float] | None, servo: float = 1.0, gait: dict | None = None
) -> float:
    """The open-loop lateral CoP sweep [mm]: the soles' and floor's ``solref``, the servos
    or the gait changed."""
    from ezr.sim.profile import scale_servos

    gait = {"steps": 10, **(gait or {})}
    pattern = plan_pattern(ezr.Config().replace(planner={"iamr_mode": mode}, gait=gait))
    scene = load_model()
    if solref is not None:
        for name in ("floor", "left_foot_collision", "right_foot_collision"):
            scene.geom_solref[scene.geom(name).id] = solref
    scale_servos(scene, servo)
    return float(simulate(pattern, model=scene).metrics()["cop_sweep_lateral_m"]) * 1e3


def levers() -> None:
    print("\n| lever (open loop) | multibody sweep [mm] | euler sweep [mm] |\n|---|---|---|")
    cases = [("as is", None, 1.0), ("stiffness and damping given directly",
              (-CONTACT_K, -CONTACT_B), 1.0)]  # fmt: skip
    cases += [(f"contact damping ×{f:g}", (-CONTACT_K, -f * CONTACT_B), 1.0) for f in (2, 4, 10)]
    cases += [("contact 4× stiffer (time constant 0.01 s)", (0.01, 1.0), 1.0)]
    cases += [(f"servos ×{f:g}", None, f) for f in (2.0, 4.0)]
    for label, solref, servo in cases:
        got = [_sweep_with(mode, solref, servo) for mode in ("multibody", "euler")]
        print(f"| {label} | {got[0]:.0f} | {got[1]:.0f} |", flush=True)
    gaits = [("double support 0.4 s", {"double_support_s": 0.4}),
             ("double support 0.8 s", {"double_support_s": 0.8}),
             ("foot height 0.02 m", {"foot_height_m": 0.02}),
             ("foot height 0.08 m", {"foot_height_m": 0.08}),
             ("stride 0 (stepping in place)", {"stride_m": 0.0}),
             ("step width 0.20 m", {"step_width_m": 0.20})]  # fmt: skip
    for label, gait in gaits:
        got = [_sweep_with(mode, None, 1.0, gait) for mode in ("multibody", "euler")]
        print(f"| {label} | {got[0]:.0f} | {got[1]:.0f} |", flush=True)


def at_single_support_start() -> None:
    """Per mode, open loop: how the robot enters each steady single support (5 ms in)."""
    print("\n| mode (open loop) | pelvis roll rate [°/s] | CoM lateral velocity off the plan "
          "[mm/s] | CoP sweep [mm] | planned in double support: largest lateral jerk [m/s³], "
          "ZMP rate [m/s] |\n|---|---|---|---|---|")  # fmt: skip
    for mode in MODES:
        pattern = plan_pattern(ezr.Config().replace(planner={"iamr_mode": mode},
                                                    gait={"steps": 10}))  # fmt: skip
        result = simulate(pattern)
        w, x, y, z = result.qpos[:, 3:7].T
        roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        dt = float(result.t[1] - result.t[0])
        rate = np.gradient(roll, dt)
        velocity = np.gradient(result.com[:, 1] - result.com_ref[:, 1], dt)
        starts = [np.searchsorted(result.t, t0) + 5 for t0, _, _ in
                  result.single_support_intervals()[2:-2]]  # fmt: skip
        sweep = result.metrics()["cop_sweep_lateral_m"] * 1e3
        step = float(pattern.meta["dt"])
        double = (pattern.support == 0) & (pattern.t > 2.0) & (pattern.t < pattern.t[-1] - 2.0)
        jerk = np.max(np.abs(np.gradient(pattern.com_acc[:, 1], step)[double]))
        zmp_rate = np.max(np.abs(np.gradient(pattern.zmp_ref[:, 1], step)[double]))
        print(
            f"| {mode} | {np.degrees(np.mean(np.abs(rate[starts]))):.2f} | "
            f"{np.mean(np.abs(velocity[starts])) * 1e3:.0f} | {sweep:.0f} | {jerk:.0f}, "
            f"{zmp_rate:.1f} |",
            flush=True,
        )


def main() -> None:
    print_provenance()
    print("| mode | stabilizer | CoP sweep across / along the sole [mm] | CoP − ZMP of the "
          "measured motion, RMS x / y [mm] | joints off the plan, max [deg] | support sole roll "
          "per step [deg] | lateral CoP on sole roll | departure from the plan's lateral ZMP by "
          "CoM position / acceleration / L̇x, RMS [mm] | CoM off its plan in the sole's "
          "frame, max [mm] | torso roll p-p [deg] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for stabilized in (False, True):
        for mode in MODES:
            print(measure(mode, stabilized), flush=True)
    levers()
    at_single_support_start()


if __name__ == "__main__":
    main()
