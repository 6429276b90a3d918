"""Figure 5: a real UE-ADL drinking trial, the four arm DOFs, recorded vs the replayed model, segment boundaries.

Headless (matplotlib Agg), PNG. The default recording is the bundled ``ADL007DR2angles.csv`` (drinking: reach
cup, cup to mouth, back to table, hand home).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Figure5", "figure5"]


@dataclass(frozen=True)
class Figure5:
    """What :func:`figure5` drew: the PNG path, the model, the plan and the per-DOF relative RMSE (D,) [-]."""

    path: Path
    model: object
    plan: object
    relative_rmse: np.ndarray


def figure5(path: str | os.PathLike, *, recording=None, rate_hz: float | None = None, model=None) -> Figure5:
    """Draw Figure 5 to ``path`` (PNG).

    Parameters
    ----------
    path : path-like
        Output PNG.
    recording : tfs.recording.Recording, optional
        Default the bundled UE-ADL drinking trial.
    rate_hz : float, optional
        Replay rate [Hz] (default the recording's).
    model : tfs.model.MovementModel, optional
        A model already fitted to ``recording`` (default: fit it here).

    Returns
    -------
    Figure5
        The PNG path, the model, the plan and the per-DOF relative RMSE.
    """
    from tfs.datasets import bundled, load_recording
    from tfs.model import fit_model
    from tfs.plotting import pyplot, save_figure
    from tfs.replay import relative_rmse, replay

    plt = pyplot()

    rec = load_recording(bundled("ADL007DR2angles.csv")) if recording is None else recording
    model = fit_model(rec) if model is None else model
    plan = replay(model)
    err = relative_rmse(rec.angles_rad, plan.theta)
    plan_out = plan if rate_hz is None else replay(model, rate_hz=rate_hz)
    t_rec = rec.time_s - rec.time_s[0]
    fig, axes = plt.subplots(rec.n_dofs, 1, figsize=(8, 1.9 * rec.n_dofs), sharex=True)
    axes = np.atleast_1d(axes)
    for d, ax in enumerate(axes):
        ax.plot(t_rec, np.rad2deg(rec.angles_rad[:, d]), color="0.6", lw=3, label="recorded")
        ax.plot(plan_out.time_s, np.rad2deg(plan_out.theta[:, d]), color="C0", lw=1.2, label="TFS model")
        for tb in model.switch_times_s[1:-1]:
            ax.axvline(tb, color="C3", lw=0.8, ls="--")
        rel = "no motion" if np.isnan(err[d]) else f"RMSE {100 * err[d]:.2f} % of range"
        ax.set_ylabel(f"{rec.joint_names[d].replace('_', ' ')}\n[deg]", fontsize=8)
        ax.set_title(rel, fontsize=8, loc="right")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Figure 5: {Path(rec.source).name}, {len(model.segments)} segments (dashed: subgoal switches)",
                 fontsize=9)
    fig.tight_layout()
    out = save_figure(fig, path, dpi=120)
    return Figure5(path=out, model=model, plan=plan_out, relative_rmse=err)
