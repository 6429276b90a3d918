"""The comparison figure (:func:`plot_comparison`): the recording against the reference mean, per DOF."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..plotting import pyplot, save_figure
from .reference import Reference
from .score import Comparison
from .wording import _pretty

__all__ = ["plot_comparison"]


def plot_comparison(reference: Reference, comparison: Comparison, path: str | os.PathLike) -> Path:
    """PNG: per DOF, the recording and the reference mean on concatenated normalised segment time [deg].

    Parameters
    ----------
    reference : Reference
    comparison : Comparison
        :func:`tfs.trainer.compare` of the recording against ``reference``.
    path : str or os.PathLike
        The PNG to write (its folder must exist).

    Returns
    -------
    pathlib.Path
    """
    plt = pyplot()
    f = comparison.features
    D = len(reference.joint_names)
    K = reference.n_segments
    n = reference.trajectory.shape[1]
    x = np.concatenate([k + np.linspace(0, 1, n) for k in range(K)])
    fig, axes = plt.subplots(D, 1, figsize=(7, 1.8 * D + 0.6), sharex=True, squeeze=False)
    for d, ax in enumerate(axes[:, 0]):
        ax.plot(x, np.degrees(reference.trajectory[:, :, d].ravel()), "k--", lw=1.2, label="reference")
        ax.plot(x, np.degrees(f.trajectory[:, :, d].ravel()), "C3", lw=1.5, label="this execution")
        for k in range(1, K):
            ax.axvline(k, color="0.7", lw=0.8)
        ax.set_ylabel(f"{_pretty(reference.joint_names[d])}\n[deg]", fontsize=8)
    axes[0, 0].legend(fontsize=8, loc="best")
    axes[0, 0].set_title(f"{reference.name}: score {comparison.score:.0f} / 100", fontsize=10)
    axes[-1, 0].set_xlabel("segment (normalised time)")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)
