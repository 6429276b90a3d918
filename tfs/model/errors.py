"""The errors of movement models, and the validation of the numbers they hold."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ModelError", "FitError", "FitWarning", "check_real", "check_array"]


class ModelError(ValueError):
    """A movement model (in memory or in a file) that is not valid; the message says where and what."""


class FitError(ModelError):
    """A fitted model that misses its recording by more than the documented bound (:func:`tfs.model.fit_problems`)."""


class FitWarning(UserWarning):
    """A fit that fails the check was kept on request (``force=True``)."""


def check_real(where: str, value, *, positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float, or :class:`ModelError` naming ``where``.

    Parameters
    ----------
    where : str
        What the value is, for the message.
    value : int or float
        The number (a bool is refused).
    positive, nonneg : bool
        Also require > 0, or >= 0.

    Returns
    -------
    float
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ModelError(f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ModelError(f"{where} must be finite, got {v!r}")
    if positive and v <= 0:
        raise ModelError(f"{where} must be > 0, got {v!r}")
    if nonneg and v < 0:
        raise ModelError(f"{where} must be >= 0, got {v!r}")
    return v


def check_array(where: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a read-only finite float array of ``shape``, or :class:`ModelError` naming ``where``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{where} must be numeric, got {type(value).__name__}") from None
    if a.shape != shape:
        raise ModelError(f"{where} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{where} contains NaN or inf")
    a.setflags(write=False)
    return a
