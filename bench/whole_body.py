"""Whole-body runs of the UI-PRMD exercises on human.urdf (the ``whole_body`` key of ``bench/robot.py --json``).

For every file m01-m10 of subject s01, correct, episode e01 (Vicon angles, ``../shared/data``): the model fitted
to every mapped column (as ``tfs fit --joints all``), performed with every mapped DOF driven by its TFS
(:func:`robots.whole_body.perform_whole_body`, default control: 420 Hz, one semi-implicit Euler substep; the
robot starts on the plan's initial state, or at rest with ``start_at_rest``).
Per file: driven DOFs, tracking RMS (max over the driven DOFs), non-finite count, peak torque / limit (and its
joint) and the saturated joints, real-time factor, and where the time of a control period goes: the TFS plan
alone (fed the run's realised angles), the robot alone (the run's plan replayed time-indexed), in microseconds.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from robots.control import TimeIndexedPlanner, simulate
from robots.experiment import TFSPlanner, plan_start_state
from robots.joint_map import load_joint_map_for, mapped_dofs
from robots.whole_body import perform_whole_body
from tfs.datasets import UI_PRMD_VICON_JOINTS, load_ui_prmd
from tfs.model import fit_model

VICON_ANGLES = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ui-prmd" / "Segmented Movements" / "Vicon" / "Angles"
ALL_COLUMNS = tuple(f"{j}.{a}" for j in UI_PRMD_VICON_JOINTS for a in ("Y", "X", "Z"))


def period_cost_us(model, robot, run, repeats: int = 3) -> dict:
    """Microseconds per control period of the TFS plan alone and of the robot alone, best of ``repeats``
    (module docstring)."""
    res = run.result
    K = len(res.time_s)
    theta_R = [np.array(row) for row in res.q_real]
    jm = load_joint_map_for(robot, model.joint_names)
    q0, qd0 = plan_start_state(model, robot, jm)
    acc = np.gradient(res.qd_desired, 1.0 / res.rate_hz, axis=0)
    plan_s = robot_s = np.inf
    for _ in range(repeats):
        planner = TFSPlanner(model, rate_hz=res.rate_hz)
        planner.reset(None)
        t0 = time.perf_counter()
        for k in range(K):
            planner.step(theta_R[k])
        plan_s = min(plan_s, time.perf_counter() - t0)
        ref = TimeIndexedPlanner(res.q_desired, res.qd_desired, acc, rate_hz=res.rate_hz)
        robot_s = min(robot_s, simulate(robot, jm, ref, duration_s=K / res.rate_hz, q0=q0, qd0=qd0).wall_time_s)
    return {"plan_us_per_period": 1e6 * plan_s / K, "robot_us_per_period": 1e6 * robot_s / K,
            "loop_us_per_period": 1e6 * res.wall_time_s / K}


def whole_body(robot, movements=tuple(f"m{m:02d}" for m in range(1, 11)), episode: str = "e01",
               start_at_rest: bool = False) -> dict:
    """The figures of the module docstring, one entry per file (``{"skipped": why}`` without the data)."""
    if not VICON_ANGLES.is_dir():
        return {"skipped": f"{VICON_ANGLES} not found"}
    cols = mapped_dofs(robot, ALL_COLUMNS)
    out = {}
    for m in movements:
        path = VICON_ANGLES / f"{m}_s01_{episode}_angles.txt.gz"
        sys.stderr.write(f"[whole_body] {path.name}\n")
        model = fit_model(load_ui_prmd(path, joints=cols))
        run = perform_whole_body(model, robot, start_at_rest=start_at_rest)
        res = run.result
        out[path.name.replace("_angles.txt.gz", "")] = {
            "driven_dofs": len(res.dofs),
            "start": "at rest" if start_at_rest else "on the plan's start state and velocity",
            "start_speed_rad_s_max": float(np.max(np.abs(model.start_velocity))),
            "tracking_rms_deg_max": float(run.tracking_rms_deg.max()),
            "tracking_rms_deg_worst_dof": res.dofs[int(np.argmax(run.tracking_rms_deg))],
            "tracking_rms_deg_median": float(np.median(run.tracking_rms_deg)),
            "non_finite": run.non_finite,
            "peak_torque_over_limit": run.peak_torque_over_limit,
            "peak_torque_joint": run.peak_torque_joint,
            "saturated": res.saturation.summary(),
            "real_time_factor": float(res.real_time_factor),
            **period_cost_us(model, robot, run),
        }
    return out
