"""The causal parts of the segmentation: velocities with a fixed lag, and segment cuts as they become final.

* :class:`LaggedVelocity`: the batch fit's Savitzky-Golay velocity (:func:`tfs.learning.savgol_velocity`, mode
  ``interp``) computed sample by sample. The velocity of sample k is known once sample k + h has arrived
  (h = half the window: 4 samples, 40 ms at 100 Hz); the first h come with the first full window, the last h
  when the stream ends. The values are the batch ones (the same local polynomial fits), to round-off.
* :class:`OnlineCuts`: the batch rule of :func:`tfs.segmentation.joint_cuts` (a local minimum of the joint-speed
  norm below ``speed_threshold_rel`` of the peak, cuts ``min_segment_s`` apart, the lower speed winning a
  conflict) with the thresholds of the same :class:`tfs.segmentation.SegmentationSettings`. Two things are not
  known online and differ from the batch rule: the peak is the peak *so far* (the batch rule uses the whole
  recording's: a cut the batch makes before a faster movement is missed online), and a cut is final once
  ``min_segment_s`` has passed after it with no lower minimum that suppresses it (the batch rule thins all
  minima at once; a long chain of minima, each suppressing the next, can be thinned differently).
  ``bench/online.py`` counts the recordings whose cuts differ.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

from ..learning import SAVGOL_POLYORDER, savgol_window
from ..segmentation import SegmentationSettings

__all__ = ["LaggedVelocity", "OnlineCuts"]


class LaggedVelocity:
    """Savitzky-Golay velocities of a stream of D angles, each h samples late (module docstring).

    Parameters
    ----------
    n_dofs : int
        D.
    rate_hz : float
        Sampling rate [Hz].
    window_s : float
        The differentiator's window [s] (``SegmentationSettings.velocity_window_s``).
    """

    def __init__(self, n_dofs: int, rate_hz: float, window_s: float) -> None:
        self.rate_hz = float(rate_hz)
        self.window = savgol_window(self.rate_hz, window_s, SAVGOL_POLYORDER)
        self.lag = self.window // 2
        self._coeffs = savgol_coeffs(self.window, SAVGOL_POLYORDER, deriv=1, delta=1.0 / self.rate_hz, use="dot")
        self._buf = np.zeros((self.window, int(n_dofs)))
        self.n_in = 0

    def push(self, theta) -> np.ndarray:
        """Take sample ``theta`` (D,) [rad]; returns the velocities [rad/s] that became known, shape (m, D), in
        sample order (m = 0, 1, or h + 1 with the first full window)."""
        self._buf = np.roll(self._buf, -1, axis=0)
        self._buf[-1] = theta
        self.n_in += 1
        if self.n_in < self.window:
            return np.zeros((0, self._buf.shape[1]))
        if self.n_in == self.window:  # the first window: its first h + 1 samples, by the polynomial fit
            return self._fit(self._buf)[: self.lag + 1]
        return (self._coeffs @ self._buf)[None, :]

    def finish(self) -> np.ndarray:
        """The last h velocities [rad/s], shape (h, D), from the last window's polynomial fit; (0, D) when the
        stream is shorter than one window (the batch fit refuses such a recording)."""
        if self.n_in < self.window:
            return np.zeros((0, self._buf.shape[1]))
        return self._fit(self._buf)[self.lag + 1:]

    def _fit(self, window: np.ndarray) -> np.ndarray:
        return savgol_filter(window, self.window, SAVGOL_POLYORDER, deriv=1, delta=1.0 / self.rate_hz, axis=0,
                             mode="interp")


class OnlineCuts:
    """Segment cuts of a stream of joint-speed norms, each reported once it is final (module docstring).

    Parameters
    ----------
    rate_hz : float
        Sampling rate [Hz].
    settings : SegmentationSettings
        ``speed_threshold_rel``, ``min_segment_s`` and ``per_dof`` (no cuts).
    """

    def __init__(self, rate_hz: float, settings: SegmentationSettings) -> None:
        self.settings = settings
        self.min_len = max(1, int(round(settings.min_segment_s * float(rate_hz))))
        self.s: list[float] = []
        self.peak = 0.0
        self.cuts: list[int] = [0]
        self._pending: list[int] = []

    def push(self, speed: float) -> list[int]:
        """Take the next sample's joint-speed norm [rad/s]; returns the cuts (sample indices) that became final."""
        s = self.s
        s.append(float(speed))
        k = len(s) - 1
        self.peak = max(self.peak, s[-1])
        if self.settings.per_dof:
            return []
        if k >= 2 and s[k] > s[k - 1]:  # a run of equal values ending at k - 1 is a minimum if it fell into it
            p = k - 1
            while p > 0 and s[p - 1] == s[p]:
                p -= 1
            if p >= 1 and s[p - 1] > s[p]:
                j = (p + k - 1) // 2  # the middle of a flat minimum, as scipy.signal.find_peaks takes it
                if s[j] < self.settings.speed_threshold_rel * self.peak:
                    self._pending.append(j)
        return self._confirm(k)

    def _confirm(self, k: int) -> list[int]:
        """Thin the pending minima against the final cuts, the lower speed first; report the kept ones that no
        minimum still to come can suppress (``min_len`` samples have passed)."""
        if not self._pending:
            return []
        s, m = self.s, self.min_len
        kept = list(self.cuts)
        keep = []
        for j in sorted(self._pending, key=lambda i: (s[i], i)):
            if j >= m and all(abs(j - c) >= m for c in kept):
                kept.append(j)
                keep.append(j)
        out = sorted(j for j in keep if k - j >= m)
        for j in out:
            self.cuts.append(j)
        # a minimum stays pending while its fate can change; one a final cut suppresses is dropped
        self._pending = [j for j in self._pending if j not in out and all(abs(j - c) >= m for c in self.cuts)
                         and j >= m]
        return out
