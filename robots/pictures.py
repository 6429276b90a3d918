"""Pictures of the humanoid: stick figures of key postures from Pinocchio's forward kinematics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from .models import Robot

__all__ = ["joint_positions", "plot_postures"]


def joint_positions(robot: Robot, q) -> np.ndarray:
    """World positions of every joint origin, shape (njoints, 3) [m] (row 0: the fixed root)."""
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
    """Draw key postures, one column per time, one colour per run (e.g. ``{"no push": [...], "push": [...]}``).

    ``postures[label]`` is a list of ``(t_s, q)``; every run lists as many, column by column (the same times, or
    the same phases of runs of different durations: name them with ``column_titles``; default ``t = <the first
    run's time>``).
    """
    from tfs.plotting import pyplot, save_figure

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
