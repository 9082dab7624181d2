"""The G1's actuators and feet are the vendor's published figures (its model's README)."""

import numpy as np
import pytest

from ezr.robots.model import load_model

#: Unitree's PD gains on the real G1 (``unitree_rl_gym``, ``deploy/deploy_real/configs/
#: g1.yaml``: legs ``kps``/``kds``, waist and arms ``arm_waist_kps``/``arm_waist_kds``)
#: and the armature of MuJoCo Menagerie's ``unitree_g1/g1_mjx.xml``, per joint class:
#: (kp [N·m/rad], kv [N·m·s/rad], armature [kg·m²]), typed here from the sources.
CITED = {
    "hip_pitch": (100, 2, 0.01017752004),
    "hip_roll": (100, 2, 0.025101925),
    "hip_yaw": (100, 2, 0.01017752004),
    "knee": (150, 4, 0.025101925),
    "ankle_pitch": (40, 2, 0.00721945),
    "ankle_roll": (40, 2, 0.00721945),
    "waist_yaw": (300, 3, 0.01017752004),
    "waist_roll": (300, 3, 0.00721945),
    "waist_pitch": (300, 3, 0.00721945),
    "shoulder_pitch": (100, 2, 0.003609725),
    "shoulder_roll": (100, 2, 0.003609725),
    "shoulder_yaw": (50, 2, 0.003609725),
    "elbow": (50, 2, 0.003609725),
    "wrist_roll": (20, 1, 0.003609725),
    "wrist_pitch": (20, 1, 0.00425),
    "wrist_yaw": (20, 1, 0.00425),
}
#: The URDF's effort limits (``g1_29dof_rev_1_0.urdf``) [N·m].
EFFORT = {"hip_pitch": 88, "hip_roll": 139, "hip_yaw": 88, "knee": 139, "ankle_pitch": 35,
          "ankle_roll": 35, "waist_yaw": 88, "waist_roll": 35, "waist_pitch": 35,
          "shoulder_pitch": 25, "shoulder_roll": 25, "shoulder_yaw": 25, "elbow": 25,
          "wrist_roll": 25, "wrist_pitch": 5, "wrist_yaw": 5}  # fmt: skip
#: The URDF's foot contact spheres in the ankle-roll link: center [m]; radius 5 mm.
SPHERES = ((-0.05, 0.025, -0.03), (-0.05, -0.025, -0.03), (0.12, 0.03, -0.03), (0.12, -0.03, -0.03))


@pytest.fixture(scope="module")
def g1():
    return load_model(robot="g1")


def _joint_class(name: str) -> str:
    return name.removesuffix("_joint").removeprefix("left_").removeprefix("right_")


def test_servo_gains_armature_and_torque_limits_are_the_cited_figures(g1):
    assert g1.nu == 29
    for a in range(g1.nu):
        joint = g1.joint(int(g1.actuator_trnid[a, 0]))
        kp, kv, armature = CITED[_joint_class(joint.name)]
        assert g1.actuator_gainprm[a, 0] == kp, joint.name
        np.testing.assert_array_equal(g1.actuator_biasprm[a, :3], [0, -kp, -kv], joint.name)
        dof = int(g1.jnt_dofadr[joint.id])
        assert g1.dof_armature[dof] == armature, joint.name
        assert g1.dof_frictionloss[dof] == 0.1, joint.name
        effort = EFFORT[_joint_class(joint.name)]
        np.testing.assert_array_equal(g1.actuator_forcerange[a], [-effort, effort], joint.name)


def test_feet_touch_the_floor_at_the_urdf_spheres_inside_the_sole_outline(g1):
    import mujoco

    for side in ("left", "right"):
        body = g1.body(f"{side}_ankle_roll_link").id
        touching = [g for g in range(g1.ngeom) if g1.geom_bodyid[g] == body and g1.geom_contype[g]]
        assert all(g1.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE for g in touching)
        centers = sorted(tuple(g1.geom_pos[g]) for g in touching)
        np.testing.assert_allclose(centers, sorted(SPHERES), atol=1e-12)
        assert all(g1.geom_size[g, 0] == 0.005 for g in touching)
        box = g1.geom(f"{side}_foot_collision")
        assert box.contype[0] == 0  # the outline the support polygon is taken from
        # The outline spans the spheres' floor points and its bottom is the floor's.
        lo, hi = box.pos[:2] - box.size[:2], box.pos[:2] + box.size[:2]
        points = np.array(SPHERES)[:, :2]
        np.testing.assert_allclose([lo[0], hi[0]], [points[:, 0].min(), points[:, 0].max()])
        np.testing.assert_allclose([lo[1], hi[1]], [points[:, 1].min(), points[:, 1].max()])
        assert box.pos[2] - box.size[2] == pytest.approx(-0.035)
        assert g1.site(f"{side}_sole").pos[2] == pytest.approx(-0.035)


def test_hardware_profile_keeps_the_g1s_real_drives_and_softens_the_others(g1):
    from ezr.sim.profile import HARDWARE, simulated_model

    hardware = simulated_model(g1, HARDWARE, np.random.default_rng(0))
    np.testing.assert_array_equal(hardware.actuator_gainprm, g1.actuator_gainprm)
    np.testing.assert_array_equal(hardware.dof_frictionloss, g1.dof_frictionloss)
    talos = load_model(robot="talos")
    softened = simulated_model(talos, HARDWARE, np.random.default_rng(0))
    np.testing.assert_allclose(softened.actuator_gainprm[:, 0], 0.25 * talos.actuator_gainprm[:, 0])
