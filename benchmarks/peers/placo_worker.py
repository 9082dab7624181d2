"""placo's side of benchmarks/bench_peers.py: a persistent worker in placo's own environment.

Reads one JSON request per line on stdin and answers one JSON line on stdout:
``{"task": "pattern" | "kinematics", "gait": {...}, "urdf": path}`` →
``{"seconds": wall time, "samples": 1 ms samples produced}``. The gait is ezr's (the G1's
default, 20 steps); placo's walk pattern generator plans it on its coarsest usable grid
(``single_support_timesteps`` such that dt ≈ 40 ms) and the answer samples it at 1 ms
(``pattern``), or runs placo's walk loop, its kinematics solver one step per 1 ms tick
(``kinematics``).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import placo

_ROBOTS: dict[str, placo.HumanoidRobot] = {}


def _parameters(gait: dict) -> placo.HumanoidParameters:
    p = placo.HumanoidParameters()
    p.single_support_duration = gait["single_support_s"]
    p.single_support_timesteps = max(1, round(gait["single_support_s"] / 0.04))
    p.double_support_ratio = gait["double_support_s"] / gait["single_support_s"]
    p.startend_double_support_ratio = gait["start_s"] / gait["single_support_s"]
    p.walk_com_height = gait["com_height_m"]
    p.walk_foot_height = gait["foot_height_m"]
    p.walk_foot_rise_ratio = gait["swing_rise_s"] / gait["single_support_s"]
    p.feet_spacing = gait["step_width_m"]
    p.foot_length = gait["foot_length_m"]
    p.foot_width = gait["foot_width_m"]
    p.walk_max_dx_forward = max(0.08, gait["stride_m"])
    duration = (gait["steps"] * (gait["single_support_s"] + gait["double_support_s"])
                + 2 * gait["start_s"])  # fmt: skip
    p.planned_timesteps = int(duration / p.dt()) + 20
    return p


def _plan(robot: placo.HumanoidRobot, gait: dict):
    parameters = _parameters(gait)
    robot.set_T_world_frame("left_foot", np.eye(4))
    robot.update_kinematics()
    T_left = robot.get_T_world_left()
    T_right = robot.get_T_world_right()
    T_right[1, 3] = T_left[1, 3] - gait["step_width_m"]
    planner = placo.FootstepsPlannerRepetitive(parameters)
    planner.configure(gait["stride_m"], 0.0, 0.0, gait["steps"])
    footsteps = planner.plan(placo.HumanoidRobot_Side.left, T_left, T_right)
    middle = parameters.has_double_support()
    supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, middle, True)
    walk = placo.WalkPatternGenerator(robot, parameters)
    com = np.array([0.0, 0.5 * (T_left[1, 3] + T_right[1, 3]), gait["com_height_m"]])
    return walk.plan(supports, com, 0.0), parameters


def pattern(robot: placo.HumanoidRobot, gait: dict) -> dict:
    start = time.perf_counter()
    trajectory, _ = _plan(robot, gait)
    omega = np.sqrt(9.81 / gait["com_height_m"])
    times = np.arange(trajectory.t_start, trajectory.t_end, 0.001)
    out = np.empty((times.size, 17))
    for i, t in enumerate(times):
        out[i, 0:3] = trajectory.get_p_world_CoM(t)
        out[i, 3:6] = trajectory.get_v_world_CoM(t)
        out[i, 6:9] = trajectory.get_a_world_CoM(t)
        out[i, 9:11] = trajectory.get_p_world_ZMP(t, omega)
        out[i, 11:14] = trajectory.get_T_world_left(t)[:3, 3]
        out[i, 14:17] = trajectory.get_T_world_right(t)[:3, 3]
    return {"seconds": time.perf_counter() - start, "samples": int(times.size)}


def kinematics(robot: placo.HumanoidRobot, gait: dict) -> dict:
    start = time.perf_counter()
    trajectory, _ = _plan(robot, gait)
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(False)
    tasks = placo.WalkTasks()
    tasks.initialize_tasks(solver, robot)
    times = np.arange(trajectory.t_start, trajectory.t_end, 0.001)
    for t in times:
        tasks.update_tasks_from_trajectory(trajectory, t)
        robot.update_kinematics()
        solver.solve(True)
    return {"seconds": time.perf_counter() - start, "samples": int(times.size)}


def main() -> None:
    for line in sys.stdin:
        request = json.loads(line)
        urdf = request["urdf"]
        if urdf not in _ROBOTS:
            _ROBOTS[urdf] = placo.HumanoidRobot(urdf, placo.Flags.ignore_collisions)
        task = {"pattern": pattern, "kinematics": kinematics}[request["task"]]
        print(json.dumps(task(_ROBOTS[urdf], request["gait"])), flush=True)


if __name__ == "__main__":
    main()
