"""Sensor noise of a recording: a robust estimate of its level, and smoothing sized by it.

A fit that follows every sample of a noisy recording learns the noise: refinement splits pieces at noise wiggles,
a differentiator turns the noise into velocities, and chains of short pieces fitted to noise amplify it. The fit
(:func:`tfs.model.fit_model`) therefore estimates each DOF's noise level first and, where it is above the
sensor floor, fits a smoothed recording instead.

- **Level**: white noise of standard deviation sigma gives third differences of standard deviation
  sigma * sqrt(20), while a human movement sampled at 30-100 Hz has third differences far below that (its jerk
  times dt^3). :func:`noise_sigma_rad` takes the median absolute third difference (robust to the movement's
  own fast stretches and to single spikes): ``sigma = 1.4826 * MAD(diff3) / sqrt(20)``.
- **Smoothing**: a Savitzky-Golay filter of degree 3, whose window is chosen by the discrepancy principle: the
  longest window whose residual (recording minus smoothed) is not larger than pure noise would leave,
  ``sigma * sqrt(1 - c0)`` (c0: the filter's centre coefficient, the share of each sample's own noise it keeps),
  with 10 % slack. A longer window would start to cut the movement itself.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

__all__ = ["noise_sigma_rad", "smooth_to_noise", "MAD_TO_SIGMA", "SMOOTH_POLYORDER"]

MAD_TO_SIGMA = 1.4826
"""Median absolute deviation -> standard deviation of a normal distribution."""

SMOOTH_POLYORDER = 3
"""Degree of the smoothing polynomial (the same family as the velocity differentiator)."""

_DIFF3_GAIN = math.sqrt(20.0)  # std of x[k+3] - 3 x[k+2] + 3 x[k+1] - x[k] for white x: sqrt(1 + 9 + 9 + 1)


def noise_sigma_rad(Q) -> np.ndarray:
    """Robust estimate of each DOF's white-noise level [rad].

    Parameters
    ----------
    Q : ndarray, shape (T, D)
        Angles [rad] at a uniform rate (T >= 4).

    Returns
    -------
    ndarray, shape (D,)
        The noise level of each DOF [rad].
    """
    Q = np.asarray(Q, dtype=float)
    if Q.ndim != 2 or Q.shape[0] < 4:
        raise ValueError(f"noise_sigma_rad needs angles of shape (T >= 4, D), got {Q.shape}")
    d3 = np.diff(Q, n=3, axis=0)
    mad = np.median(np.abs(d3 - np.median(d3, axis=0)), axis=0)
    return MAD_TO_SIGMA * mad / _DIFF3_GAIN


def smooth_to_noise(q, sigma_rad: float, *, max_window: int | None = None) -> tuple[np.ndarray, int]:
    """One DOF's angles q (T,) [rad] smoothed for a noise level ``sigma_rad`` (module docstring).

    Returns (smoothed q, the window in samples); window 1 means q is returned unchanged (no window of at least
    5 samples keeps the residual at the noise level, or the noise is 0).
    """
    q = np.asarray(q, dtype=float)
    T = q.size
    limit = T if max_window is None else min(T, int(max_window))
    best, best_w = q, 1
    if not sigma_rad > 0:
        return best, best_w
    w = SMOOTH_POLYORDER + 2 if (SMOOTH_POLYORDER + 2) % 2 else SMOOTH_POLYORDER + 3
    while w <= limit:
        c0 = float(savgol_coeffs(w, SMOOTH_POLYORDER)[w // 2])
        s = savgol_filter(q, w, SMOOTH_POLYORDER, mode="interp")
        residual = float(np.sqrt(np.mean((q - s) ** 2)))
        if residual > 1.1 * sigma_rad * math.sqrt(max(1.0 - c0, 0.0)):
            break
        best, best_w = s, w
        w += 2
    return best, best_w
