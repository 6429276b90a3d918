"""Whole-body runs of the UI-PRMD exercises on human.urdf (the ``whole_body`` key of ``bench/robot.py --json``).

For every file m01-m10 of subject s01, correct, episode e01 (Vicon angles, ``../shared/data``): the model fitted
to every mapped column (as ``tfs fit --joints all``), performed with every mapped DOF driven by its TFS
(:func:`robots.whole_body.perform_whole_body`, default control: 420 Hz, one semi-implicit Euler substep).
Per file: driven DOFs, tracking RMS (max over the driven DOFs), non-finite count, peak torque / limit and the
saturated joints, real-time factor.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from robots.joint_map import mapped_dofs
from robots.whole_body import perform_whole_body
from tfs.datasets import UI_PRMD_VICON_JOINTS, load_ui_prmd
from tfs.model import fit_model

VICON_ANGLES = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ui-prmd" / "Segmented Movements" / "Vicon" / "Angles"
ALL_COLUMNS = tuple(f"{j}.{a}" for j in UI_PRMD_VICON_JOINTS for a in ("Y", "X", "Z"))


def whole_body(robot, movements=tuple(f"m{m:02d}" for m in range(1, 11)), episode: str = "e01") -> dict:
    """The figures of the module docstring, one entry per file (``{"skipped": why}`` without the data)."""
    if not VICON_ANGLES.is_dir():
        return {"skipped": f"{VICON_ANGLES} not found"}
    cols = mapped_dofs(robot, ALL_COLUMNS)
    out = {}
    for m in movements:
        path = VICON_ANGLES / f"{m}_s01_{episode}_angles.txt.gz"
        sys.stderr.write(f"[whole_body] {path.name}\n")
        model = fit_model(load_ui_prmd(path, joints=cols))
        run = perform_whole_body(model, robot)
        res = run.result
        out[path.name.replace("_angles.txt.gz", "")] = {
            "driven_dofs": len(res.dofs),
            "tracking_rms_deg_max": float(run.tracking_rms_deg.max()),
            "tracking_rms_deg_worst_dof": res.dofs[int(np.argmax(run.tracking_rms_deg))],
            "tracking_rms_deg_median": float(np.median(run.tracking_rms_deg)),
            "non_finite": run.non_finite,
            "peak_torque_over_limit": run.peak_torque_over_limit,
            "saturated": res.saturation.summary(),
            "real_time_factor": float(res.real_time_factor),
        }
    return out
