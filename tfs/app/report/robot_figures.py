"""Figures of the humanoid: Figure 6 (the push bends the plan), the joint torques, and stick figures of key
postures from Pinocchio's forward kinematics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.experiment import PushExperiment
from robots.models import Robot
from tfs.plotting import pyplot, save_figure

__all__ = ["joint_positions", "plot_figure6", "plot_postures", "plot_torques"]


def joint_positions(robot: Robot, q) -> np.ndarray:
    """World positions of every joint origin (row 0: the fixed root).

    Parameters
    ----------
    robot : Robot
        The robot.
    q : array-like, shape (nq,)
        Configuration [rad].

    Returns
    -------
    ndarray, shape (njoints, 3)
        Joint origins in the world frame [m].
    """
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return np.array([data.oMi[j].translation.copy() for j in range(robot.model.njoints)])


def _view_axes(robot: Robot) -> tuple[tuple[int, int], tuple[int, int], str, str]:
    """Index pairs (horizontal, vertical) for a front and a side view, given the robot's up axis."""
    up = int(np.argmax(np.abs(np.asarray(robot.gravity, dtype=float))))
    if up == 1:  # ISB: Y up, X anterior, Z right
        return (2, 1), (0, 1), "Z (right) [m]", "X (anterior) [m]"
    return (1, 2), (0, 2), "Y (left) [m]", "X (forward) [m]"


def plot_postures(robot: Robot, postures: dict[str, list[tuple[float, np.ndarray]]], path: str | Path, *,
                  title: str = "", column_titles: list[str] | None = None) -> Path:
    """Draw key postures, front and side views, one column per time, one colour per run.

    Parameters
    ----------
    robot : Robot
        The robot (its forward kinematics places the joints).
    postures : dict of str to list of (float, ndarray)
        Per run (e.g. ``{"no push": [...], "push": [...]}``) a list of ``(t_s, q)``; every run lists as many,
        column by column (the same times, or the same phases of runs of different durations).
    path : str or Path
        The PNG to write.
    title : str
        Figure title (default: the robot's name).
    column_titles : list of str, optional
        One per column (default ``t = <the first run's time>``).

    Returns
    -------
    Path
        The PNG written.

    Raises
    ------
    ValueError
        When the runs list different numbers of postures or the titles do not match the columns.
    """
    plt = pyplot()
    labels = list(postures)
    times = [t for t, _ in postures[labels[0]]]
    if any(len(postures[label]) != len(times) for label in labels):
        raise ValueError(f"every run must list {len(times)} postures, got "
                         f"{ {label: len(postures[label]) for label in labels} }")
    if column_titles is not None and len(column_titles) != len(times):
        raise ValueError(f"column_titles has {len(column_titles)} titles for {len(times)} columns")
    front, side, front_label, side_label = _view_axes(robot)
    parents = robot.model.parents
    colors = ["k", "r", "b", "g"]
    fig, axes = plt.subplots(2, len(times), figsize=(2.3 * len(times), 5.2), squeeze=False)
    for col, t in enumerate(times):
        for row, (h, v) in enumerate((front, side)):
            ax = axes[row, col]
            for li, label in enumerate(labels):
                q = postures[label][col][1]
                P = joint_positions(robot, q)
                for j in range(2, robot.model.njoints):
                    p = parents[j]
                    ax.plot([P[p, h], P[j, h]], [P[p, v], P[j, v]], color=colors[li % 4], lw=1.4,
                            alpha=0.9 if li == 0 else 0.7, label=label if j == 2 else None)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            if row == 0:
                ax.set_title(column_titles[col] if column_titles else f"t = {t:.1f} s", fontsize=9)
            ax.set_xlabel(front_label if row == 0 else side_label, fontsize=7)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(title or f"{robot.name}: key postures (front and side views)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=90)


def plot_figure6(exp: PushExperiment, path: str | Path, *, title: str = "", triggered: PushExperiment | None = None,
                 switches_s=()) -> Path:
    """Figure 6: real, planned and adapted trajectories of the driven DOFs with and without the push, and torques.

    Parameters
    ----------
    exp : PushExperiment
        The runs.
    path : str or Path
        The PNG to write.
    title : str
        Figure title (default: the paper's caption).
    triggered : PushExperiment, optional
        The same push under the triggered sub-goal policy (its real trajectory is drawn too).
    switches_s : sequence of float
        Sub-goal switch times to mark [s].

    Returns
    -------
    Path
        The PNG written.
    """
    plt = pyplot()
    dofs = exp.free.dofs
    n = len(dofs)
    fig, axes = plt.subplots(n + 1, 1, figsize=(8, 2.0 * (n + 1)), sharex=True)
    t = exp.free.time_s
    if triggered is not None:  # its run is longer: the unperturbed run holds its final posture
        for ax in axes:
            ax.set_xlim(0.0, float(triggered.pushed.time_s[-1]))
    for k, ax in enumerate(axes[:n]):
        for p in exp.pushes:
            ax.axvspan(p.t_start_s, p.t_end_s, color="orange", alpha=0.2)
        for s in switches_s:
            ax.axvline(s, color="k", lw=0.6, ls=":")
        if triggered is not None:
            ax.plot(triggered.pushed.time_s, np.rad2deg(triggered.pushed.q_real[:, k]), color="g", lw=1.0,
                    label="real (push, triggered)")
        ax.plot(t, np.rad2deg(exp.free.q_desired[:, k]), "k--", lw=1, label="plan (no push)")
        ax.plot(t, np.rad2deg(exp.pushed.q_desired[:, k]), "b", lw=1.2, label="adapted plan (push)")
        ax.plot(t, np.rad2deg(exp.pushed.q_real[:, k]), "r", lw=1.2, label="real (push)")
        if exp.indexed is not None:
            ax.plot(t, np.rad2deg(exp.indexed.q_real[:, k]), color="gray", lw=0.8, label="real, time-indexed plan")
        ax.set_ylabel(f"{dofs[k].replace('right_', '').replace('_', ' ')}\n[deg]", fontsize=8)
    axes[0].legend(fontsize=7, loc="best", ncol=2)
    ax = axes[n]
    for k in range(n):
        ax.plot(t, exp.pushed.tau[:, k], lw=1, label=dofs[k].replace("right_", ""))
    ax.set_ylabel("torque (push)\n[N m]", fontsize=8)
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7, ncol=2)
    axes[0].set_title(title or "Figure 6: the push bends the plan; the arm returns to it")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def plot_torques(exp, joint_map, path: Path) -> Path:
    """Torques of the driven joints, without and with the push, beside their effort limits.

    Parameters
    ----------
    exp : PushExperiment
        The runs.
    joint_map : JointMap
        Maps (at least) the driven DOFs of the runs.
    path : str or Path
        The PNG to write.

    Returns
    -------
    Path
        The PNG written.
    """
    plt = pyplot()
    jm = joint_map.select(exp.free.dofs)
    limits = exp.free.saturation.limit_nm[jm.index]
    axes = np.atleast_1d(plt.subplots(len(exp.free.dofs), 1, figsize=(8, 1.8 * len(exp.free.dofs)), sharex=True)[1])
    for k, ax in enumerate(axes):
        ax.plot(exp.free.time_s, exp.free.tau[:, k], "k", lw=1, label="no push")
        ax.plot(exp.pushed.time_s, exp.pushed.tau[:, k], "r", lw=1, label="push")
        for sign in (1, -1):
            ax.axhline(sign * limits[k], color="gray", ls="--", lw=0.8, label="effort limit" if sign > 0 else None)
        ax.set_ylabel(f"{jm.joints[k]}\n[N m]", fontsize=8)
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("time [s]")
    fig = axes[0].figure
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)
