"""Fitting a multi-joint movement model to a recording (paper §2.2, §3.4, §4).

Per DOF, piece after piece, with the replay's initial condition (:mod:`tfs.model.fit_dof`,
:mod:`tfs.model.fit_piece`): the recording is cut at the zero-velocity points of the whole movement
(:mod:`tfs.segmentation`) and of each DOF, jumps (a step between two samples that no human joint makes) get a
piece of their own, noisy DOFs are fitted smoothed (:mod:`tfs.noise`), and the regressors are the stepper's
converged solution (:mod:`tfs.stepper`), so the fit's accuracy holds at any replay rate. The result is checked
against its recording (:func:`fit_problems`): a model that misses it by more than the documented bound raises
:class:`FitError` naming the DOF, the segment and the error (``force=True`` keeps it with a warning).

The choices and the measurements behind them: docs/measurements/model.md.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .. import __version__
from ..learning import savgol_velocity
from ..noise import SMOOTH_POLYORDER, noise_sigma_rad, smooth_to_noise
from ..params import PAPER, TFSParams
from ..recording import SPIKE_SPEED_RAD_S, RecordingWarning, format_ranges
from ..segmentation import segment
from ..stepper import MAX_RATE_HZ, MIN_RATE_HZ
from .errors import FitError, FitWarning
from .fit_dof import fit_dof
from .settings import DEFAULT_FIT, FitSettings
from .values import MovementModel, Piece, Segment

__all__ = ["fit_model", "model_rate", "fit_problems", "find_jumps", "stretch_velocity", "MAX_FAST_STEP_FRACTION"]


def find_jumps(Q, rate_hz: float, jump_speed_rad_s: float) -> np.ndarray:
    """Sample intervals k (from sample k to k + 1) over which some DOF moves faster than ``jump_speed_rad_s``.

    Parameters
    ----------
    Q : ndarray, shape (T, D)
        Joint angles [rad].
    rate_hz : float
        Sampling rate [Hz].
    jump_speed_rad_s : float
        The speed above which a step is a jump [rad/s].

    Returns
    -------
    ndarray of int
        The sorted ks.
    """
    speed = np.abs(np.diff(np.asarray(Q, dtype=float), axis=0)) * float(rate_hz)
    return np.flatnonzero(np.any(speed > jump_speed_rad_s, axis=1))


def stretch_velocity(Q, rate_hz: float, window_s: float, jumps) -> np.ndarray:
    """Savitzky-Golay velocity [rad/s] of Q (T, D), taken separately on each stretch between jump intervals.

    A differentiator window that straddles a jump would smear it into large velocities on both sides; a stretch
    too short for the window gets finite differences (and a single sample zero velocity).

    Parameters
    ----------
    Q : ndarray, shape (T, D)
        Joint angles [rad].
    rate_hz : float
        Sampling rate [Hz].
    window_s : float
        The Savitzky-Golay window [s].
    jumps : sequence of int
        The jump intervals (:func:`find_jumps`).

    Returns
    -------
    ndarray, shape (T, D)
        Velocities [rad/s].
    """
    Q = np.asarray(Q, dtype=float)
    T = Q.shape[0]
    starts = [0] + [int(k) + 1 for k in jumps]
    ends = [int(k) + 1 for k in jumps] + [T]
    out = np.zeros_like(Q)
    for a, b in zip(starts, ends):
        if b - a < 2:
            continue
        try:
            out[a:b] = savgol_velocity(Q[a:b], rate_hz, window_s=window_s)
        except ValueError:  # shorter than the window
            out[a:b] = np.gradient(Q[a:b], 1.0 / rate_hz, axis=0)
    return out


MAX_FAST_STEP_FRACTION = 0.5
"""A recording in which more than this fraction of the steps of every DOF is faster than
:data:`tfs.recording.SPIKE_SPEED_RAD_S` (2000 deg/s) is no human movement at its stated rate: the rate (or the
time column's unit) is wrong, and the fit refuses it instead of fitting a movement a thousand times too fast."""


def _check_sampling(recording, where: str) -> None:
    """Refuse a recording whose sampling rate cannot be right (a time column in milliseconds, a wrong --rate)."""
    rate = float(recording.rate_hz)
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        hint = ("; is the time column in milliseconds? it must be in seconds" if rate < MIN_RATE_HZ else "")
        raise FitError(f"{where}: sampled at {rate:g} Hz (time step {1.0 / rate:g} s), outside the {MIN_RATE_HZ:g} to "
                       f"{MAX_RATE_HZ:g} Hz a movement model is stepped at{hint}")
    speed = np.abs(np.diff(np.asarray(recording.angles_rad, dtype=float), axis=0)) * rate
    if speed.shape[0] >= 2:
        fast = np.mean(speed > SPIKE_SPEED_RAD_S, axis=0)
        if np.all(fast > MAX_FAST_STEP_FRACTION):
            raise FitError(f"{where}: at {rate:g} Hz, {100 * float(fast.min()):.0f} % or more of every DOF's steps "
                           f"are faster than {math.degrees(SPIKE_SPEED_RAD_S):.0f} deg/s, which no human joint "
                           "moves: the sampling rate is wrong (check --rate, or that the time column is in seconds)")


def model_rate(rate_hz: float) -> float:
    """The rate [Hz] a model keeps: ``rate_hz`` rounded to 1e-9 relative, so that piece instants are whole sample
    counts / rate (the median-step rate of float time stamps is 99.99999999999991 Hz for 100 Hz files)."""
    rate = float(rate_hz)
    return float(np.round(rate, max(0, 9 - int(math.floor(math.log10(rate))))))


def fit_model(recording, *, settings: FitSettings = DEFAULT_FIT, params: TFSParams = PAPER,
              source: str | None = None, force: bool = False) -> MovementModel:
    """Fit a multi-joint movement model to a recording (module docstring).

    A DOF whose noise level (:func:`tfs.noise.noise_sigma_rad`) is above ``settings.noise_floor_rad`` is fitted
    smoothed (:func:`tfs.noise.smooth_to_noise`), and its pieces are not split below the noise left.

    Parameters
    ----------
    recording : tfs.recording.Recording
        Joint angles ``angles_rad`` (T, D) at a uniform ``rate_hz``.
    settings : FitSettings
        The fit's settings.
    params : TFSParams
        The base bank (the paper's by default).
    source : str, optional
        Provenance path (default ``recording.source``).
    force : bool
        Return a model that fails the fit check (:func:`fit_problems`) with a warning instead of raising
        :class:`FitError`.

    Returns
    -------
    MovementModel
        Its replay at any rate is the converged solution the fit matched to the recording.

    Raises
    ------
    FitError
        When the recording's sampling cannot be right, or the fitted model fails the fit check.
    """
    raw = np.asarray(recording.angles_rad, dtype=float)
    _check_sampling(recording, recording.source if source is None else source)
    # The median-step rate of float time stamps is off by round-off (99.99999999999991 Hz for 100 Hz files): the
    # model keeps the rate rounded to 1e-9 relative, so that piece instants are whole sample counts / rate.
    rate = model_rate(recording.rate_hz)
    T, D = raw.shape
    seg_settings = settings.segmentation
    where = recording.source if source is None else source
    sigma = noise_sigma_rad(raw) if T >= 4 else np.zeros(D)
    Q = raw.copy()
    windows = [1] * D
    for d in range(D):
        if sigma[d] > settings.noise_floor_rad:
            Q[:, d], windows[d] = smooth_to_noise(raw[:, d], float(sigma[d]))
    jumps = find_jumps(Q, rate, settings.jump_speed_rad_s)
    if jumps.size:
        worst = np.abs(np.diff(Q, axis=0))[jumps]
        fast = np.any(worst * rate > settings.jump_speed_rad_s, axis=0)
        names = sorted({recording.joint_names[d] for d in np.flatnonzero(fast)})
        warnings.warn(f"{where}: {', '.join(names)} jump(s) by up to {math.degrees(float(worst.max())):.1f} deg in one "
                      f"sample (faster than {settings.jump_speed_rad_s:g} rad/s) between rows "
                      f"{format_ranges(jumps.tolist())} and the next (a tracking artefact, most likely); each jump is "
                      "fitted as a piece of its own with the bank time-scaled to one sample",
                      RecordingWarning, stacklevel=2)
        Qd = stretch_velocity(Q, rate, seg_settings.velocity_window_s, jumps)
    else:
        Qd = savgol_velocity(Q, rate, window_s=seg_settings.velocity_window_s)
    seg = segment(Q, rate, seg_settings, theta_dot=Qd)
    v_start = Qd[0] if settings.use_start_velocity else np.zeros(D)
    jump_cuts = np.concatenate([jumps, jumps + 1]).astype(int)
    # a piece that fits within the noise left in the signal is not split further
    noise_left = [float(sigma[d]) * _smoothed_noise_gain(windows[d]) if sigma[d] > settings.noise_floor_rad else 0.0
                  for d in range(D)]
    fits = [fit_dof(Q[:, d], Qd[:, d], np.union1d(seg.dof_boundaries[d], jump_cuts), rate, params, settings,
                    float(v_start[d]), frozenset(int(k) for k in jumps), noise_rad=noise_left[d])
            for d in range(D)]
    plan = np.column_stack([f.plan for f in fits])
    segments = []
    for b0, b1 in zip(seg.boundaries[:-1], seg.boundaries[1:]):
        pieces = []
        for d in range(D):
            pieces.append(tuple(Piece(t_start_s=p.k0 / rate, duration_s=(p.k1 - p.k0) / rate, goal=p.goal,
                                      weights=p.weights, params=p.params)
                                for p in fits[d].pieces if b0 <= p.k0 < b1))
        segments.append(Segment(t_start_s=b0 / rate, duration_s=(b1 - b0) / rate, start=Q[b0], goal=Q[b1],
                                pieces=tuple(pieces)))
    rom = np.ptp(raw, axis=0)
    rmse = np.sqrt(np.mean((plan - raw) ** 2, axis=0))
    provenance = {
        "source": str(recording.source if source is None else source),
        "sha256": recording.sha256(),
        "n_samples": int(T),
        "software": f"tfs {__version__}",
        "noise_sigma_rad": [float(s) for s in sigma],
        "smoothing_window_samples": [int(w) for w in windows],
        "fit_rmse_rad": [float(e) for e in rmse],
    }
    model = MovementModel(joint_names=tuple(recording.joint_names), rate_hz=rate, start=Q[0], start_velocity=v_start,
                          segments=tuple(segments), params=params, fit=settings, provenance=provenance)
    problems = fit_problems(raw, plan, sigma, settings, joint_names=recording.joint_names,
                            boundaries=seg.boundaries, rate_hz=rate)
    if problems:
        text = f"{where}: the fitted model does not reproduce its recording: " + "; ".join(problems)
        if not force:
            raise FitError(text + ". Check the recording (noise, gaps, artefacts) or the fit settings; pass "
                           "force=True (tfs fit --force) to keep the model anyway")
        warnings.warn(text + " (kept: force=True)", FitWarning, stacklevel=2)
    return model


def _smoothed_noise_gain(window: int) -> float:
    """Standard deviation of white noise after the smoothing of :func:`tfs.noise.smooth_to_noise` [-]."""
    if window <= 1:
        return 1.0
    from scipy.signal import savgol_coeffs

    return float(np.sqrt(np.sum(savgol_coeffs(window, SMOOTH_POLYORDER) ** 2)))


def fit_problems(recorded, plan, sigma_rad, settings: FitSettings, *, joint_names, boundaries, rate_hz) -> list:
    """What is wrong with a fit, one message per DOF (empty: none), against the documented bounds.

    A DOF fails when its plan misses the recording by an RMSE above ``max(max_error_rel * ROM, 3 sigma)`` (sigma:
    its noise level) or leaves the recorded range by more than ``range_margin_rel * ROM + 3 sigma + 1 mrad``
    (a divergent fit is caught here).

    Parameters
    ----------
    recorded, plan : ndarray, shape (T, D)
        The recording and the model's plan [rad].
    sigma_rad : array_like, shape (D,)
        Each DOF's noise level [rad].
    settings : FitSettings
        ``max_error_rel`` and ``range_margin_rel``.
    joint_names : sequence of str
        The DOF names, for the messages.
    boundaries : array_like of int
        Segment cuts [samples], for the messages.
    rate_hz : float
        Sampling rate [Hz].

    Returns
    -------
    list of str
        One message per failing DOF.
    """
    out = []
    rom = np.ptp(recorded, axis=0)
    for d, name in enumerate(joint_names):
        err = plan[:, d] - recorded[:, d]
        if not np.all(np.isfinite(err)):
            out.append(f"{name}: the plan is not finite")
            continue
        rmse = float(np.sqrt(np.mean(err ** 2)))
        bound = max(settings.max_error_rel * float(rom[d]), 3.0 * float(sigma_rad[d]), 1e-6)
        margin = settings.range_margin_rel * float(rom[d]) + 3.0 * float(sigma_rad[d]) + 1e-3
        lo, hi = float(recorded[:, d].min()) - margin, float(recorded[:, d].max()) + margin
        k = int(np.argmax(np.abs(err)))
        seg = int(np.searchsorted(np.asarray(boundaries), k, side="right")) - 1
        where = f"segment {max(seg, 0)} (t = {k / rate_hz:.2f} s)"
        if rmse > bound:
            pct = f"{100 * rmse / rom[d]:.2f} % of its range" if rom[d] > 0 else f"{rmse:.3g} rad"
            out.append(f"{name}: RMSE {pct}, above the bound of {100 * settings.max_error_rel:g} % (worst in {where})")
        elif plan[:, d].min() < lo or plan[:, d].max() > hi:
            out.append(f"{name}: the plan leaves the recorded range [{lo:.3f}, {hi:.3f}] rad, reaching "
                       f"{plan[k, d]:.3f} rad in {where}")
    return out
