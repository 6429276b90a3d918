"""The humanoid performs a whole recorded movement: every recorded joint that a joint map drives, each by its TFS.

A recording's joints are chosen by the robot's shipped joint maps (:func:`robots.joint_map.mapped_dofs`): for a
UI-PRMD Vicon file, every one of its 117 ``<joint>.<axis>`` columns that ``human/ui_prmd_vicon.json`` maps; for
any other file, its joints. The model fitted to them (``tfs fit --joints all``) is performed under computed
torque with every mapped joint driven by its TFS (:class:`robots.experiment.TFSPlanner`, theta_R fed back), the
other joints holding their zero posture. The robot starts on the plan's initial state
(:func:`robots.experiment.plan_start_state`: the episodes start mid-movement, and a robot started at rest there
saturated its hips and knees in the first 30 ms). Measured by ``python bench/robot.py --json`` (key
``whole_body``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.control import DEFAULT_CONTROL, ControlSettings, SimulationResult, simulate
from robots.experiment import TFSPlanner, plan_start_state
from robots.joint_map import load_joint_map_for
from robots.models import Robot

__all__ = ["WholeBodyRun", "perform_whole_body"]


@dataclass(frozen=True, kw_only=True, eq=False)
class WholeBodyRun:
    """One whole-body performance and its figures.

    Attributes
    ----------
    result : SimulationResult
        The run.
    tracking_rms_deg : ndarray, shape (n_dofs,)
        RMS of desired - real per driven DOF [deg].
    peak_torque_over_limit : float
        Largest peak |tau| / effort limit over every joint of the robot (driven and held).
    peak_torque_joint : str
        The URDF joint where that ratio is largest.
    non_finite : int
        Non-finite values in the state history (0 unless the plant diverged).
    """

    result: SimulationResult
    tracking_rms_deg: np.ndarray
    peak_torque_over_limit: float
    peak_torque_joint: str
    non_finite: int


def perform_whole_body(model, robot: Robot, *, control: ControlSettings = DEFAULT_CONTROL,
                       settle_s: float = 1.0, start_at_rest: bool = False) -> WholeBodyRun:
    """Perform ``model`` on ``robot`` with every one of its DOFs driven by its TFS.

    Parameters
    ----------
    model : tfs.model.MovementModel
        Fitted to mapped joints (every DOF must have a map on ``robot``).
    robot : Robot
        The robot, fixed at its root.
    control : ControlSettings
        Rate, gains and integration (default :data:`robots.control.DEFAULT_CONTROL`).
    settle_s : float
        Simulated time after the movement [s].
    start_at_rest : bool
        Start the robot at rest in the start posture instead of on the plan's start velocity (for comparison).

    Returns
    -------
    WholeBodyRun

    Raises
    ------
    robots.joint_map.UnmappedJointsError
        Before running, when some DOFs of the model have no map on ``robot`` (all named).
    """
    jm = load_joint_map_for(robot, model.joint_names)
    q0, qd0 = plan_start_state(model, robot, jm)
    res = simulate(robot, jm, TFSPlanner(model, rate_hz=control.rate_hz), duration_s=model.duration_s + settle_s,
                   q0=q0, qd0=None if start_at_rest else qd0, control=control)
    sat = res.saturation
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = sat.peak_abs_tau_nm / sat.limit_nm
    ratio = np.where(np.isfinite(ratio), ratio, 0.0)
    worst = int(np.argmax(ratio))
    return WholeBodyRun(result=res, tracking_rms_deg=np.rad2deg(np.sqrt(np.mean(res.tracking_error ** 2, axis=0))),
                        peak_torque_over_limit=float(ratio[worst]), peak_torque_joint=robot.joint_names[worst],
                        non_finite=int(np.count_nonzero(~np.isfinite(res.q))))
