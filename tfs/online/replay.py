"""A recording replayed through the online learner, sample by sample, with its error over time.

:func:`learn_online` pushes a :class:`tfs.recording.Recording` into an :class:`tfs.online.OnlineLearner` as a
sensor would deliver it (``realtime=True`` waits for each sample's instant) and times every push. The timeline
(:class:`TimelineRow`) gives, every ``every_s`` seconds of the stream, the error while learning (the RLS's
a-priori error of the position, before each update) and the error of the segments closed so far.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from ..model import DEFAULT_FIT, FitSettings, MovementModel
from ..params import PAPER, TFSParams
from .learner import OnlineLearner

__all__ = ["TimelineRow", "OnlineRun", "learn_online", "TIMELINE_COLUMNS"]

TIMELINE_COLUMNS = ("t_s", "segments_closed", "learning_rms_deg", "learning_rel_pct", "closed_rmse_deg")


@dataclass(frozen=True)
class TimelineRow:
    """The learner at one instant of the stream.

    Attributes
    ----------
    t_s : float
        Stream time [s] (the last sample handled).
    segments_closed : int
        Segments closed by then.
    learning_rms_deg : float
        RMS a-priori error of the window ending at ``t_s``, the worst DOF [deg].
    learning_rel_pct : float
        The same relative to each DOF's range of motion so far, the worst DOF [%].
    closed_rmse_deg : float
        RMSE of the closed segments' plan against the recording, the worst DOF [deg] (nan before the first).
    """

    t_s: float
    segments_closed: int
    learning_rms_deg: float
    learning_rel_pct: float
    closed_rmse_deg: float


@dataclass(frozen=True)
class OnlineRun:
    """What :func:`learn_online` returns.

    Attributes
    ----------
    model : MovementModel
        The learned model.
    learner : OnlineLearner
        The learner, finished (its segments, a-priori errors).
    timeline : list of TimelineRow
        The error over time.
    push_s : ndarray, shape (T,)
        Wall time of each push [s] (a segment's re-basing falls in the push that closes it).
    finish_s : float
        Wall time of :meth:`OnlineLearner.finish` [s].
    """

    model: MovementModel
    learner: OnlineLearner
    timeline: list
    push_s: np.ndarray
    finish_s: float

    @property
    def cost_per_sample_us(self) -> float:
        """Mean wall time per sample, pushes and finish together [us]."""
        return 1e6 * (float(self.push_s.sum()) + self.finish_s) / max(self.push_s.size, 1)

    def timeline_dicts(self) -> list[dict]:
        """The timeline as JSON-ready dicts (columns :data:`TIMELINE_COLUMNS`)."""
        return [asdict(r) for r in self.timeline]


def learn_online(recording, *, settings: FitSettings = DEFAULT_FIT, params: TFSParams = PAPER,
                 forgetting: float = 1.0, rebase: bool = True, realtime: bool = False, every_s: float = 0.5,
                 force: bool = False, progress=None) -> OnlineRun:
    """Replay ``recording`` through an :class:`OnlineLearner` (module docstring).

    Parameters
    ----------
    recording : tfs.recording.Recording
        Angles ``angles_rad`` (T, D) at ``rate_hz``.
    settings : FitSettings
        The learner's settings.
    params : TFSParams
        The base bank.
    forgetting : float
        Lambda in (0, 1].
    rebase : bool
        Re-base each segment at its true goal (:class:`OnlineLearner`).
    realtime : bool
        Deliver each sample at its instant (sleeping in between), as a live sensor would.
    every_s : float
        Spacing of the timeline's rows [s].
    force : bool
        Keep a model that fails the fit check, with a warning.
    progress : callable, optional
        ``progress(samples_done, samples_total)``, called about once a second of stream time.

    Returns
    -------
    OnlineRun
    """
    Q = np.asarray(recording.angles_rad, dtype=float)
    rate = float(recording.rate_hz)
    learner = OnlineLearner(recording.joint_names, rate, settings=settings, params=params, forgetting=forgetting,
                            rebase=rebase, source=str(recording.source))
    push_s = np.empty(Q.shape[0])
    start = time.perf_counter()
    every = max(1, int(round(rate)))
    for k, q in enumerate(Q):
        if realtime:
            wait = start + k / rate - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        t0 = time.perf_counter()
        learner.push(q)
        push_s[k] = time.perf_counter() - t0
        if progress is not None and k % every == 0:
            progress(k, Q.shape[0])
    t0 = time.perf_counter()
    model = learner.finish(force=force)
    finish_s = time.perf_counter() - t0
    return OnlineRun(model=model, learner=learner, timeline=timeline(learner, Q, rate, every_s), push_s=push_s,
                     finish_s=finish_s)


def timeline(learner: OnlineLearner, Q: np.ndarray, rate_hz: float, every_s: float) -> list:
    """The error over time of a finished learner on its stream ``Q`` (T, D) [rad] (:class:`TimelineRow`).

    Parameters
    ----------
    learner : OnlineLearner
        Finished.
    Q : ndarray, shape (T, D)
        The stream [rad].
    rate_hz : float
        Its rate [Hz].
    every_s : float
        Row spacing [s].

    Returns
    -------
    list of TimelineRow
    """
    err = np.array(learner.errors_rad)
    T = err.shape[0]
    step = max(1, int(round(every_s * rate_hz)))
    plan = learner.plan()
    lo, hi = np.minimum.accumulate(Q, axis=0), np.maximum.accumulate(Q, axis=0)
    rows = []
    for end in list(range(step, T, step)) + [T]:
        window = err[end - step if end - step >= 0 else 0:end]
        rms = np.sqrt(np.mean(window ** 2, axis=0))
        rom = np.maximum(hi[end - 1] - lo[end - 1], 1e-9)
        closed = [g for g in learner.segments if g.closed_at <= end - 1 + learner.velocity_lag]
        if closed:
            n = closed[-1].k1 + 1
            closed_rmse = float(np.rad2deg(np.max(np.sqrt(np.mean((plan[:n] - Q[:n]) ** 2, axis=0)))))
        else:
            closed_rmse = float("nan")
        rows.append(TimelineRow(t_s=(end - 1) / rate_hz, segments_closed=len(closed),
                                learning_rms_deg=float(np.rad2deg(rms.max())),
                                learning_rel_pct=float(100 * np.max(rms / rom)), closed_rmse_deg=closed_rmse))
    return rows
