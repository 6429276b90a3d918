"""Accuracy of a plan against a recording: the per-DOF RMSE relative to the range of motion."""

from __future__ import annotations

import numpy as np

__all__ = ["relative_rmse"]


def relative_rmse(recorded, planned) -> np.ndarray:
    """Per-DOF RMSE of ``planned`` against ``recorded`` divided by the DOF's recorded range of motion.

    Parameters
    ----------
    recorded, planned : ndarray, shape (T, D)
        Angles [rad] on the same grid.

    Returns
    -------
    ndarray, shape (D,)
        RMSE / (max - min of the recorded DOF) [-]; NaN for a DOF that does not move
    (range 0), where the ratio is undefined.
    """
    a = np.asarray(recorded, dtype=float)
    b = np.asarray(planned, dtype=float)
    if a.shape != b.shape or a.ndim != 2:
        raise ValueError(f"recorded and planned must have the same shape (T, D), got {a.shape} and {b.shape}")
    rmse = np.sqrt(np.mean((a - b) ** 2, axis=0))
    rom = a.max(axis=0) - a.min(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(rom > 0, rmse / np.where(rom > 0, rom, 1.0), np.nan)
