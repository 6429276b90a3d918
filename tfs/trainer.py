"""The Virtual Trainer: compare an execution of an exercise with a reference, score it, recognise it (paper §3.1, §4
item 5: "weight space as the metric", left there as future work).

Fixed representation of one execution (:func:`features`)
--------------------------------------------------------
A comparison needs the same structure for every execution, so each one is cut into the *reference's* number of
segments K and every segment is fitted per DOF by one mixture of the paper's N = 20 primitives:

1. **Cuts**: the K - 1 deepest local minima of the joint-speed norm ``||theta'||`` (Savitzky-Golay velocity),
   at least ``min_segment_s`` apart and from the ends. When the paper's zero-velocity rule
   (:func:`tfs.segmentation.segment`) finds exactly K - 1 cuts these are the same points (both keep the slowest
   minimum of a conflict); on UI-PRMD m07-m10 it finds K = 2 for 319 of 394 episodes and 1, 3, 4 or 5 for the rest
   (a pause at the apex, a start while still moving), so it cannot give a fixed structure alone. A recording with
   fewer than K - 1 usable minima is refused (:class:`TrainerError`): it cannot hold the reference's segments.
2. **Time normalisation per segment**: the segment is resampled onto ``n_grid`` points of normalised time
   s in [0, 1], and the bank is the paper's run over a nominal ``nominal_s`` second, i.e. for a segment of
   duration T the bank ``TFSParams.time_scaled(nominal_s / T)`` (tau, beta, mu scaled together). The weights then
   describe *shape*, independent of speed; the durations are kept as the separate timing features. Why: the same
   exercise done 30 % slower must not look like a different shape (it is reported as timing).
3. **Scale-invariant gain**: eps = 0.005 G^2 (:mod:`tfs.model`): the normalised primitives x_i / G do not depend
   on G, so one basis serves every DOF and segment (G ~ 0 stays well defined).
4. **Fit in displacement-weighted coordinates** u_i = G w_i [rad]: the plan of a segment is
   ``theta_start + sum_i u_i xhat_i(s)``; ``sum u = G`` exactly. This is :func:`tfs.learning.fit_constrained`'s
   problem written in u (identical for G != 0: the ridge ``lambda ||w - 1/N||^2`` with lambda relative to the
   regressors' scale, which is proportional to G^2, is ``lambda' ||u - G/N||^2``), and stays finite for a DOF that
   barely moves, where w = u / G is meaningless. Target: position plus ``velocity_weight`` x velocity (in
   normalised time), ridge ``ridge_rel`` = 1e-3: weights stable enough to be features (measured below).

Features: ``U`` (K, D, N) in the metric of the basis (``U @ L.T`` with ``L^T L`` the Gram matrix of xhat, so a
Euclidean distance between them is the RMS difference of the fitted displacement over normalised time, in rad),
``G`` (K, D) the goals (amplitude) [rad], ``start`` (D,) the start posture [rad], ``log_duration`` (K,) [log s].

Reference and score (:func:`make_reference`, :func:`compare`)
-------------------------------------------------------------
A :class:`Reference` holds the mean features of one or several correct demonstrations and their spread (std,
floored by :data:`SPREAD_FLOORS`, which is all a one-demonstration reference has). Every feature is z-scored by
the spread. Two deviations:

- **unsupervised** ``D = mean over groups (shape, amplitude, start, timing) of the RMS z`` of the group: 0 at the
  reference; score ``100 * 2 ** (-(D / D_HALF) ** 2)`` with :data:`D_HALF` = 2 (2 spreads: score 50).
- **learned** (when :func:`make_reference` is also given incorrect executions): an L2-regularised logistic
  regression (l2 = 3) on the z-scored features, plus |z| of every goal and the RMS z of the shape per segment and
  DOF (a deviation of either sign: too much or too little abduction), learns a direction w;
  ``s = design(z) . w`` (0 at the reference mean, :func:`learned_deviation`), score
  ``100 * 2 ** (-max(s, 0) / s_half)`` with s_half the midpoint between the median s of the correct and the
  incorrect training executions (score 50 at the learned boundary, 100 at or "better than" the reference).

**Cyclic alignment** (:meth:`Reference.align`): when the demonstrations are closed cycles (net displacement below
:data:`CYCLIC_RATIO` of the largest segment's), a recording is compared in the cyclic shift of its K segments
(:meth:`Features.shifted`) with the smallest unsupervised deviation, and the reference's demonstrations are aligned
to their own mean before averaging (3 rounds): the same out-and-back exercise started from the other end (UI-PRMD
m09: s01 starts at the external end, s02-s05 at the internal end) is then one mode.

**Joints.** A UI-PRMD shoulder exercise is done wrong with the trunk as much as with the arm (leaning or
twisting to reach the range), so its references are over the four arm DOFs and the thorax
(:data:`tfs.datasets.UI_PRMD_TRAINER_JOINTS`; ``tfs compare --make-reference ... --joints ui-prmd``).

Measured (``bench/trainer.py``, UI-PRMD Vicon, leave-one-subject-out, ROC AUC correct vs incorrect, m07 m08 m09
m10), arm and thorax: the 0-100 score 0.934 0.956 0.917 0.963, learned deviation s 0.936 0.954 0.921 0.960,
unsupervised D 0.92 0.91 0.87 0.83, trajectory baseline on the same joints 0.93 0.93 0.79 0.92, the same learner
on sampled joint angles instead of weights (``bench/trainer.py``'s learned trajectory baseline: same cuts,
alignment, z-scoring and l2) 0.87 0.90 0.93 0.88; recognition 0.964 (UI-PRMD), 0.903 (UE-ADL, arm only). The arm
alone on the same frames: score 0.929 0.937 0.896 0.906, learned s 0.915 0.937 0.900 0.899, unsupervised D 0.80
0.82 0.79 0.67, baseline 0.91 0.83 0.76 0.83, learned trajectory baseline 0.86 0.89 0.78 0.79, recognition 0.952.
The paper's conjecture that weight space compares movements better than joint space holds for a learned score
(weights beat sampled angles with the same learner in 7 of these 8 comparisons, m09 with the thorax the
exception) but not for an unsupervised distance (the nearest-reference joint-angle RMSE beats D in 3 of 4
exercises with either joint set; D wins on m09). The thorax was one of five joint sets tried (arm; arm + thorax, + right
clavicle, + pelvis, + thorax and clavicle); choosing the set inside each fold by an inner leave-one-subject-out
loop over the four training subjects (one set for all four exercises) gives 0.930 0.928 0.919 0.984, and every
inner loop ranks the arm alone last or second to last. With the thorax l2 = 1, 3, 10 give m09 0.916 0.917 0.908.
Without the cyclic alignment m09's learned AUC is 0.61; with alignment but the signed z only (arm) 0.91 0.91 0.91
0.83 (m10's incorrect executions deviate both ways: over- and under-elevation, plane too frontal or too
sagittal). l2 = 3 and :data:`HEADING_FLOOR` were chosen on the pooled arm-only numbers. With the arm alone m09 is
limited by offsets between subjects (all of s05's correct repetitions score above the boundary learned from the
others: its shoulder flexion and rotation range differ by 2-5 spreads); within each held-out subject it separates
at 0.90-1.00. Tried on the arm alone without gain: an ensemble over l2, a nearest-correct-demonstration distance
as a feature, robust (MAD) spreads, scoring each training subject against a reference without it, a tie-free
score mapping, fewer shape coordinates (the 2-12 leading eigenmodes of the Gram matrix).

Older measurements (arm only, before the cyclic alignment and the sign-free terms), on UI-PRMD Vicon m07-m10,
leave-one-subject-out (ROC AUC correct vs incorrect, m07 m08 m09 m10). The first three rows were
``bench/trainer.py`` then; the others are exploratory variants on the same features (without the spread floors),
kept for the record of what was tried:

===================================================================  =====  =====  =====  =====
deviation                                                             m07    m08    m09    m10
===================================================================  =====  =====  =====  =====
learned direction, shape + goals + start + durations, l2 = 1 (score)   0.91   0.91   0.61   0.84
unsupervised D (correct demonstrations only)                          0.80   0.82   0.63   0.68
baseline: joint-angle RMSE to the nearest correct execution after     0.90   0.84   0.76   0.84
time normalisation (whole movement resampled to 101 points)
learned direction, weights only (U), no floors                        0.96   0.85   0.53   0.83
per-group nearest-reference distances + learned non-negative weights   0.73   0.89   0.64   0.60
signed deviation from the nearest reference + learned direction        0.85   0.78   0.54   0.85
===================================================================  =====  =====  =====  =====

m09 (internal-external rotation) failed there because its correct executions were not one mode (subject s01
rotates from +10 to -114 deg, the others from about -70 to +15 deg): the same cycle started from the other end,
which the cyclic alignment now compares in its best shift.

Recognition (:func:`classify`): the reference with the smallest :func:`recognition_distance` (RMS z of shape, start
posture and heading, the unit vector of each segment's goal displacement; amplitude and timing left out) among
those whose joints the recording has and whose segments it can hold. With D (all four groups) UI-PRMD recognition
was 0.916: incorrect m07 (abduction) with a smaller range looked like m10 (scaption) by amplitude; the heading
(plane of movement) tells them apart whatever the range.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.signal import find_peaks

from . import __version__
from .files import atomic_write, load_json
from .learning import null_space_basis, primitive_regressors, savgol_velocity
from .params import PAPER, settings_kwargs

__all__ = [
    "TrainerError",
    "TrainerSettings",
    "DEFAULT_TRAINER",
    "Features",
    "Reference",
    "Comparison",
    "Deviation",
    "features",
    "make_reference",
    "compare",
    "classify",
    "trajectory_rmse",
    "learned_deviation",
    "score_features",
    "recognition_distance",
    "save_reference",
    "load_reference",
    "load_references",
    "reference_from_model",
    "plot_comparison",
    "REFERENCE_FORMAT",
    "REFERENCE_VERSION",
    "SPREAD_FLOORS",
    "D_HALF",
    "OTHER_EXERCISE_D",
]

REFERENCE_FORMAT = "tfs-trainer-reference"
REFERENCE_VERSION = 2

SPREAD_FLOORS = {"shape": math.radians(1.0), "amplitude": math.radians(5.0), "start": math.radians(5.0),
                 "timing": math.log(1.15)}
"""Smallest spread per feature group: 1 deg per gram coordinate of the shape (the fit error is ~0.1-0.6 deg),
5 deg of amplitude and of start posture (marker placement differs this much between sessions), 15 % of duration.
A one-demonstration reference has only these."""

D_HALF = 2.0
"""Unsupervised deviation (RMS z per group, averaged) that scores 50: two spreads of the correct demonstrations."""

OTHER_EXERCISE_D = 6.0
"""Unsupervised deviation above which the recording is reported as probably another exercise, not scored."""

GROUPS = ("shape", "amplitude", "start", "timing")

HEADING_FLOOR = 0.1
"""Smallest spread of the heading (unit vector of a segment's goal displacement over the DOFs): 0.1 is about
6 deg of the direction of movement in joint space."""

RECOGNITION_GROUPS = ("shape", "start", "heading")
"""Feature groups of the recognition distance (:func:`recognition_distance`): the course, the start posture and
the direction of movement, not its size or speed (an incorrect execution with a smaller range of motion is still
the same exercise)."""

CYCLIC_RATIO = 0.25
"""A reference is a closed cycle (out and back) when its demonstrations' net displacement over all segments is
below this fraction of their largest segment's displacement (median over the demonstrations)."""


class TrainerError(ValueError):
    """A recording or reference that cannot be compared; the message says why and what to do."""


@dataclass(frozen=True, kw_only=True)
class TrainerSettings:
    """Hyper-parameters of the fixed representation (module docstring: how they were chosen).

    Attributes
    ----------
    n_grid : int — samples of normalised time per segment.
    nominal_s : float — every segment is mapped onto a movement of this duration for the bank [s].
    ridge_rel : float — Tikhonov weight relative to the mean squared regressor.
    velocity_weight : float — weight of the velocity (normalised time) in the fit target [-].
    min_segment_s : float — shortest segment of a forced cut [s].
    eps_rel : float — eps = eps_rel * G^2 (scale-invariant gain).
    l2 : float — regularisation of the learned direction (logistic regression on z-scored features).
    """

    n_grid: int = 101
    nominal_s: float = 1.0
    ridge_rel: float = 1e-3
    velocity_weight: float = 0.1
    min_segment_s: float = 0.3
    eps_rel: float = 0.005
    l2: float = 3.0

    def __post_init__(self) -> None:
        if isinstance(self.n_grid, bool) or not isinstance(self.n_grid, int) or self.n_grid < 25:
            raise TrainerError(f"TrainerSettings.n_grid must be an int >= 25, got {self.n_grid!r}")
        for name in ("nominal_s", "min_segment_s", "eps_rel", "l2"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
                raise TrainerError(f"TrainerSettings.{name} must be a positive number, got {v!r}")
        for name in ("ridge_rel", "velocity_weight"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
                raise TrainerError(f"TrainerSettings.{name} must be a number >= 0, got {v!r}")

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, data: dict) -> "TrainerSettings":
        return cls(**settings_kwargs(cls, data, what="trainer setting", error=TrainerError))


DEFAULT_TRAINER = TrainerSettings()

_BASIS_CACHE: dict = {}


def _basis(settings: TrainerSettings):
    """Normalised primitives xhat, vhat (n_grid, N) over s in [0, 1], the Gram factor L, and the fit operator."""
    key = (settings.n_grid, settings.nominal_s, settings.eps_rel, settings.ridge_rel, settings.velocity_weight)
    if key not in _BASIS_CACHE:
        n = settings.n_grid
        # A nominal_s-second movement on a grid of n samples over s in [0, 1]: the paper's bank time-scaled by
        # nominal_s (so rates are per unit of normalised time), eps relative to G = 1.
        p = replace(PAPER, eps=settings.eps_rel).time_scaled(settings.nominal_s)
        X, V = primitive_regressors(p, [1.0], n_samples=n, rate_hz=n - 1)
        X, V = X[:, 0, :], V[:, 0, :]
        N = X.shape[1]
        a = settings.velocity_weight
        A = np.vstack([X, a * V])
        Z = null_space_basis(N)
        lam = settings.ridge_rel * float(np.mean(np.sum(A * A, axis=0)))
        AZ = A @ Z
        # z = (Z'A'AZ + lam I)^-1 Z'A' (b - A u0): the constrained ridge LS in null-space coordinates.
        op = Z @ np.linalg.solve(AZ.T @ AZ + lam * np.eye(N - 1), AZ.T)
        gram = X.T @ X / n
        L = np.linalg.cholesky(gram + 1e-12 * np.trace(gram) * np.eye(N)).T
        for arr in (X, V, op, L):
            arr.setflags(write=False)
        _BASIS_CACHE[key] = (X, V, A, op, L)
    return _BASIS_CACHE[key]


def fit_displacement_weights(q, qd, *, settings: TrainerSettings = DEFAULT_TRAINER) -> np.ndarray:
    """Constrained ridge fit of one segment in u = G w coordinates on the normalised grid.

    Parameters
    ----------
    q : ndarray, shape (n_grid, D) — angles [rad] on normalised time s in [0, 1].
    qd : ndarray, shape (n_grid, D) — dq/ds [rad per unit normalised time].

    Returns
    -------
    U : ndarray, shape (D, N) — u_i = G w_i [rad], ``U.sum(axis=1) == q[-1] - q[0]``.
    """
    X, V, A, op, _ = _basis(settings)
    N = X.shape[1]
    dq = q - q[0]
    G = dq[-1]
    a = settings.velocity_weight
    b = np.vstack([dq, a * qd])  # (2 n_grid, D)
    u0 = np.outer(np.ones(N) / N, G)  # (N, D)
    return (u0 + op @ (b - A @ u0)).T


def speed_minima_cuts(theta_dot, n_segments: int, rate_hz: float, *, min_segment_s: float, where: str = "recording"):
    """Boundaries of ``n_segments`` segments at the deepest minima of the joint-speed norm.

    Parameters
    ----------
    theta_dot : ndarray, shape (T, D) — velocities [rad/s]; rate_hz : float [Hz].

    Returns
    -------
    ndarray of int, shape (n_segments + 1,) — sample indices, first 0, last T - 1.
    """
    s = np.sqrt(np.sum(np.asarray(theta_dot, float) ** 2, axis=1))
    n = s.size
    ml = max(1, int(round(min_segment_s * rate_hz)))
    if n - 1 < ml * n_segments or n < 3:
        raise TrainerError(f"{where}: {n / rate_hz:.2f} s is too short to hold the reference's {n_segments} "
                           f"segment(s) of at least {min_segment_s} s; record the whole exercise")
    minima, _ = find_peaks(-s)
    kept: list[int] = []
    for k in sorted(minima.tolist(), key=lambda i: (s[i], i)):
        if len(kept) == n_segments - 1:
            break
        if k < ml or n - 1 - k < ml or any(abs(k - j) < ml for j in kept):
            continue
        kept.append(k)
    if len(kept) < n_segments - 1:
        raise TrainerError(
            f"{where}: found {len(kept) + 1} segment(s) between speed minima at least {min_segment_s} s apart, the "
            f"reference has {n_segments}; the recording is too short or incomplete (e.g. it stops before the return "
            "movement) to be compared with it")
    return np.array([0, *sorted(kept), n - 1], dtype=int)


@dataclass(frozen=True, kw_only=True)
class Features:
    """The fixed representation of one execution (module docstring).

    Attributes
    ----------
    joint_names : tuple of str, length D.
    U : ndarray, shape (K, D, N) — displacement-weighted weights u = G w [rad] per segment and DOF.
    G : ndarray, shape (K, D) — goal displacement per segment [rad].
    start : ndarray, shape (D,) — start posture [rad].
    duration_s : ndarray, shape (K,) — segment durations [s].
    trajectory : ndarray, shape (K, n_grid, D) — the angles on normalised time per segment [rad].
    cuts_s : ndarray, shape (K + 1,) — segment boundaries from the recording's first sample [s] (of the recording
        as cut, before any :meth:`shifted`).
    shift : int — the segment of the recording (as cut) that is segment 1 here (:meth:`shifted`; 0 as recorded).
    """

    joint_names: tuple
    U: np.ndarray
    G: np.ndarray
    start: np.ndarray
    duration_s: np.ndarray
    trajectory: np.ndarray
    cuts_s: np.ndarray
    shift: int = 0

    @property
    def n_segments(self) -> int:
        return int(self.G.shape[0])

    def weights(self) -> np.ndarray:
        """The mixture weights w = u / G, shape (K, D, N) (NaN where |G| < 1e-6 rad: w is undefined there)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            w = self.U / self.G[..., None]
        return np.where(np.abs(self.G[..., None]) < 1e-6, np.nan, w)

    def vector(self, settings: TrainerSettings = DEFAULT_TRAINER) -> dict:
        """Feature groups as flat vectors: shape (U in the Gram metric), amplitude, start, timing, and the heading
        (unit vector of each segment's goal displacement, used for recognition)."""
        L = _basis(settings)[4]
        nrm = np.linalg.norm(self.G, axis=1, keepdims=True)
        return {"shape": (self.U @ L.T).ravel(), "amplitude": self.G.ravel(), "start": self.start.copy(),
                "timing": np.log(self.duration_s), "heading": (self.G / np.maximum(nrm, 1e-6)).ravel()}

    def shifted(self, j: int) -> "Features":
        """The same execution started at its segment ``j`` (cyclic shift of the segments; 0: itself).

        For a closed cycle (out and back) this is the exercise started from the other end: the start posture
        becomes the posture at the j-th cut (``start + sum of the first j goals``)."""
        K = self.n_segments
        j = int(j) % K
        if j == 0:
            return self
        idx = [(j + k) % K for k in range(K)]
        return replace(self, U=self.U[idx], G=self.G[idx], start=self.start + self.G[:j].sum(axis=0),
                       duration_s=self.duration_s[idx], trajectory=self.trajectory[idx], shift=(self.shift + j) % K)


def features(recording, n_segments: int, *, joint_names: Sequence[str] | None = None,
             settings: TrainerSettings = DEFAULT_TRAINER) -> Features:
    """Fit the fixed representation of one execution (module docstring).

    Parameters
    ----------
    recording : tfs.recording.Recording — angles_rad (T, D) at a uniform rate.
    n_segments : int — K, the number of segments to cut (the reference's).
    joint_names : sequence of str, optional — the DOFs to use, in this order (default all of the recording's).

    Raises
    ------
    TrainerError — missing joints, a recording without movement, or one too short for K segments.
    """
    where = getattr(recording, "source", "recording")
    names = tuple(recording.joint_names)
    if joint_names is not None:
        missing = [n for n in joint_names if n not in names]
        if missing:
            raise TrainerError(f"{where}: the reference's joint(s) {', '.join(missing)} are not in the recording "
                               f"(it has {', '.join(names)}); record the same joints or use a reference of these")
        idx = [names.index(n) for n in joint_names]
        names = tuple(joint_names)
    else:
        idx = list(range(len(names)))
    Q = np.asarray(recording.angles_rad, dtype=float)[:, idx]
    rate = float(recording.rate_hz)
    if not isinstance(n_segments, (int, np.integer)) or n_segments < 1:
        raise TrainerError(f"n_segments must be an int >= 1, got {n_segments!r}")
    if float(np.max(np.ptp(Q, axis=0))) < math.radians(1.0):
        raise TrainerError(f"{where}: no joint moves more than 1 deg: a recording without movement cannot be scored")
    try:
        Qd = savgol_velocity(Q, rate)
    except ValueError as exc:
        raise TrainerError(f"{where}: too short to compare ({exc})") from None
    cuts = speed_minima_cuts(Qd, int(n_segments), rate, min_segment_s=settings.min_segment_s, where=where)
    n = settings.n_grid
    sg = np.linspace(0.0, 1.0, n)
    U, G, dur, traj = [], [], [], []
    for k0, k1 in zip(cuts[:-1], cuts[1:]):
        T = (k1 - k0) / rate
        sk = (np.arange(k0, k1 + 1) - k0) / (k1 - k0)
        q = np.column_stack([np.interp(sg, sk, Q[k0:k1 + 1, d]) for d in range(Q.shape[1])])
        qd = np.column_stack([np.interp(sg, sk, Qd[k0:k1 + 1, d]) for d in range(Q.shape[1])]) * T
        U.append(fit_displacement_weights(q, qd, settings=settings))
        G.append(q[-1] - q[0])
        dur.append(T)
        traj.append(q)
    out = Features(joint_names=names, U=np.array(U), G=np.array(G), start=Q[cuts[0]].copy(),
                   duration_s=np.array(dur), trajectory=np.array(traj), cuts_s=cuts / rate)
    return out


# ---------------------------------------------------------------------------------------------------------------
# reference


@dataclass(frozen=True, kw_only=True)
class Reference:
    """Mean features and spread of correct demonstrations (optionally a learned direction).

    Attributes
    ----------
    name : str — the exercise (e.g. ``'m07'`` or ``'drinking'``).
    joint_names : tuple of str; n_segments : int — K.
    mean, spread : dict group -> ndarray — feature means and spreads (flat vectors, see :meth:`Features.vector`).
    trajectory : ndarray, shape (K, n_grid, D) — mean angles on normalised time [rad] (for plots and words).
    direction : ndarray or None — learned w on the learner's design (:func:`_design`); ``s_half`` its scale.
    n_demos : int; n_incorrect : int; settings : TrainerSettings; provenance : dict.
    cyclic : bool — a closed cycle: a recording is compared in the cyclic shift of its segments that fits best
        (:meth:`align`).
    """

    name: str
    joint_names: tuple
    n_segments: int
    mean: dict
    spread: dict
    trajectory: np.ndarray
    direction: np.ndarray | None = None
    s_half: float | None = None
    n_demos: int = 1
    n_incorrect: int = 0
    settings: TrainerSettings = field(default=DEFAULT_TRAINER)
    provenance: dict = field(default_factory=dict)
    cyclic: bool = False

    def z(self, f: Features, groups: Sequence[str] = GROUPS) -> dict:
        """z-scores of the features of ``f`` per group (dict group -> flat array)."""
        v = f.vector(self.settings)
        return {g: (v[g] - self.mean[g]) / self.spread[g] for g in groups}

    def align(self, f: Features) -> Features:
        """``f`` in the cyclic shift of its segments with the smallest unsupervised deviation (a cyclic reference;
        otherwise ``f`` itself): an out-and-back exercise started from the other end is the same exercise."""
        if not self.cyclic or f.n_segments < 2:
            return f
        cands = [f.shifted(j) for j in range(f.n_segments)]
        return cands[int(np.argmin([unsupervised_deviation(self, c) for c in cands]))]


def _zcat(z: dict) -> np.ndarray:
    return np.concatenate([z[g] for g in GROUPS])


def _design(ref: "Reference", z: dict) -> np.ndarray:
    """The learner's input: the z-scores (signed), then the size of the deviation regardless of its sign: |z| of
    every goal and the RMS z of the shape per segment and DOF (an exercise can be done wrong both ways, e.g. too
    little or too much abduction, which one signed direction cannot score)."""
    K, D = ref.n_segments, len(ref.joint_names)
    shape = np.sqrt(np.mean(z["shape"].reshape(K, D, -1) ** 2, axis=2)).ravel()
    return np.concatenate([_zcat(z), np.abs(z["amplitude"]), shape])


def learned_deviation(ref: "Reference", f: Features) -> float:
    """s = design(z) . w of features ``f`` (already aligned, :meth:`Reference.align`): 0 at the reference mean."""
    if ref.direction is None:
        raise TrainerError(f"reference {ref.name!r} has no learned direction (built without incorrect executions)")
    return float(_design(ref, ref.z(f)) @ ref.direction)


def score_features(ref: "Reference", f: Features) -> tuple[float, str, float]:
    """(score 0-100, method, deviation) of features ``f`` (aligned, :meth:`Reference.align`): the learned
    deviation s mapped by ``100 * 2 ** (-max(s, 0) / s_half)`` when the reference has a learned direction, else
    the unsupervised D by ``100 * 2 ** (-(D / D_HALF) ** 2)`` (module docstring)."""
    if ref.direction is not None:
        s = learned_deviation(ref, f)
        return 100.0 * 2.0 ** (-max(s, 0.0) / ref.s_half), "learned", s
    D = unsupervised_deviation(ref, f)
    return 100.0 * 2.0 ** (-((D / D_HALF) ** 2)), "unsupervised", D


def _logistic(X: np.ndarray, y: np.ndarray, l2: float) -> tuple[np.ndarray, float]:
    """L2-regularised logistic regression by Newton's method (intercept not penalised)."""
    n, p = X.shape
    Xa = np.column_stack([X, np.ones(n)])
    beta = np.zeros(p + 1)
    R = l2 * np.eye(p + 1)
    R[-1, -1] = 1e-9
    for _ in range(100):
        eta = np.clip(Xa @ beta, -30, 30)
        pr = 1.0 / (1.0 + np.exp(-eta))
        g = Xa.T @ (pr - y) + R @ beta
        H = Xa.T @ (Xa * (pr * (1 - pr))[:, None]) + R
        step = np.linalg.solve(H, g)
        beta -= step
        if np.max(np.abs(step)) < 1e-10:
            break
    return beta[:-1], float(beta[-1])


def make_reference(correct: Sequence, *, incorrect: Sequence = (), name: str | None = None,
                   n_segments: int | None = None, joint_names: Sequence[str] | None = None,
                   settings: TrainerSettings = DEFAULT_TRAINER) -> Reference:
    """Build a reference from one or several correct demonstrations (and optionally incorrect executions).

    Parameters
    ----------
    correct : sequence of Recording — correct executions of one exercise (same joints).
    incorrect : sequence of Recording — optional incorrect executions: a direction separating them is learned.
    name : str, optional — the exercise's name (default from the first recording's dataset info, else 'exercise').
    n_segments : int, optional — K (default: the most common count of the paper's zero-velocity segmentation
        over the correct demonstrations).
    joint_names : sequence of str, optional — DOFs to use (default the first recording's).

    Returns
    -------
    Reference
    """
    from .segmentation import segment

    correct = list(correct)
    if not correct:
        raise TrainerError("make_reference needs at least one correct demonstration")
    names = tuple(joint_names) if joint_names is not None else tuple(correct[0].joint_names)
    if n_segments is None:
        counts = []
        for r in correct:
            try:
                counts.append(segment(np.asarray(r.select(names).angles_rad), r.rate_hz).n_segments)
            except ValueError:
                continue
        if not counts:
            raise TrainerError("none of the correct demonstrations can be segmented")
        vals, cnt = np.unique(counts, return_counts=True)
        n_segments = int(vals[np.argmax(cnt)])
    F, skipped = [], []
    for r in correct:
        try:
            F.append(features(r, n_segments, joint_names=names, settings=settings))
        except TrainerError as exc:
            if len(correct) == 1:
                raise
            skipped.append(str(exc))  # one unusable demonstration among several is left out, and said so
    if not F:
        raise TrainerError("none of the correct demonstrations can be cut into "
                           f"{n_segments} segment(s): {skipped[0]}")
    floors = dict(SPREAD_FLOORS, heading=HEADING_FLOOR)

    def stats(FF):
        V = [f.vector(settings) for f in FF]
        mean = {g: np.mean([v[g] for v in V], axis=0) for g in floors}
        spread = {g: np.maximum(np.std([v[g] for v in V], axis=0), floors[g]) for g in floors}
        for g in floors:
            mean[g].setflags(write=False)
            spread[g].setflags(write=False)
        return mean, spread

    # closed cycle: the net displacement over all segments is small against the largest segment's
    ratios = [np.linalg.norm(f.G.sum(axis=0)) / max(float(np.max(np.linalg.norm(f.G, axis=1))), 1e-9) for f in F]
    cyclic = bool(n_segments >= 2 and float(np.median(ratios)) < CYCLIC_RATIO)
    if name is None:
        info = getattr(correct[0], "info", None)
        name = getattr(info, "movement", None) or getattr(info, "task_name", None) or "exercise"
    mean, spread = stats(F)
    ref = Reference(name=str(name), joint_names=names, n_segments=int(n_segments), mean=mean, spread=spread,
                    trajectory=np.mean([f.trajectory for f in F], axis=0), n_demos=len(F), settings=settings,
                    cyclic=cyclic,
                    provenance={"sources": [str(getattr(r, "source", "")) for r in correct],
                                "skipped": skipped, "software": f"tfs {__version__}"})
    if cyclic:
        # demonstrations started from either end of the cycle: align them to the reference, re-average (3 rounds)
        F0 = F
        for _ in range(3):
            A = [ref.align(f) for f in F0]
            if [a.shift for a in A] == [f.shift for f in F]:
                break
            F = A
            mean, spread = stats(F)
            ref = replace(ref, mean=mean, spread=spread, trajectory=np.mean([f.trajectory for f in F], axis=0))
    incorrect = list(incorrect)
    if incorrect:
        Fi = []
        for r in incorrect:
            try:
                Fi.append(ref.align(features(r, n_segments, joint_names=names, settings=settings)))
            except TrainerError:
                continue  # an incorrect execution that cannot even be cut teaches no direction
        if len(Fi) >= 2 and len(F) >= 2:
            F = [ref.align(f) for f in F0] if cyclic else F
            Zc = np.array([_design(ref, ref.z(f)) for f in F])
            Zi = np.array([_design(ref, ref.z(f)) for f in Fi])
            X = np.vstack([Zc, Zi])
            y = np.concatenate([np.zeros(len(Zc)), np.ones(len(Zi))])
            w, _ = _logistic(X, y, settings.l2)
            sc, si = float(np.median(Zc @ w)), float(np.median(Zi @ w))
            s_half = 0.5 * (sc + si)
            if s_half > 0:
                ref = replace(ref, direction=w, s_half=s_half, n_incorrect=len(Fi))
    return ref


# ---------------------------------------------------------------------------------------------------------------
# comparison


@dataclass(frozen=True, kw_only=True)
class Deviation:
    """One finding in words, with its numbers: ``kind`` in shape/amplitude/start/timing; segment 1-based or None."""

    kind: str
    joint: str | None
    segment: int | None
    value: float
    unit: str
    z: float
    text: str

    def to_dict(self) -> dict:
        return {"kind": self.kind, "joint": self.joint, "segment": self.segment, "value": self.value,
                "unit": self.unit, "z": self.z, "text": self.text}


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """The result of :func:`compare`.

    Attributes
    ----------
    score : float — 0..100, 100 = as the reference.
    deviation : float — the deviation the score maps (learned s, or unsupervised D).
    unsupervised_d : float — D (module docstring); method : 'learned' or 'unsupervised'.
    per_dof : dict joint -> dict of numbers (amplitude difference per segment [deg], shape RMS [deg], z).
    per_segment : list of dicts (duration, reference duration, ratio).
    deviations : tuple of Deviation — the findings in words, largest first.
    features : Features — of the recording.
    """

    score: float
    deviation: float
    unsupervised_d: float
    method: str
    reference_name: str
    per_dof: dict
    per_segment: list
    deviations: tuple
    features: Features

    def to_dict(self) -> dict:
        return {"score": self.score, "reference": self.reference_name, "method": self.method,
                "deviation": self.deviation, "unsupervised_deviation": self.unsupervised_d,
                "per_dof": self.per_dof, "per_segment": self.per_segment,
                "deviations": [d.to_dict() for d in self.deviations],
                "cuts_s": self.features.cuts_s.tolist()}


def _segment_label(ref: Reference, k: int) -> str:
    G = ref.mean["amplitude"].reshape(ref.n_segments, -1)[k]
    d = int(np.argmax(np.abs(G)))
    verb = "increases" if G[d] > 0 else "decreases"
    return f"segment {k + 1} (where {_pretty(ref.joint_names[d])} {verb} by {abs(math.degrees(G[d])):.0f} deg)"


def _pretty(name: str) -> str:
    return name.replace("_", " ")


def unsupervised_deviation(ref: Reference, f: Features) -> float:
    """D: the mean over feature groups of the RMS z-score (module docstring)."""
    z = ref.z(f)
    return float(np.mean([np.sqrt(np.mean(z[g] ** 2)) for g in GROUPS]))


def compare(reference: Reference, recording, *, references: Sequence[Reference] = ()) -> Comparison:
    """Score ``recording`` against ``reference`` and describe the deviations.

    Parameters
    ----------
    reference : Reference
    recording : tfs.recording.Recording
    references : sequence of Reference — optional library: when the recording looks like another exercise, the
        error message names the closest one.

    Raises
    ------
    TrainerError — other joints, too short for the reference's segments, no movement, or another exercise
        (unsupervised deviation above :data:`OTHER_EXERCISE_D`).
    """
    f = reference.align(features(recording, reference.n_segments, joint_names=reference.joint_names,
                                 settings=reference.settings))
    D = unsupervised_deviation(reference, f)
    where = getattr(recording, "source", "recording")
    if D > OTHER_EXERCISE_D:
        guess = ""
        if references:
            try:
                best, dist = classify(recording, references)
                guess = f"; it is closest to reference {best.name!r} (recognition distance {dist:.1f})"
            except TrainerError:
                guess = "; none of the other references fits it either"
        raise TrainerError(f"{where}: this does not look like {reference.name!r}: its deviation is {D:.1f} "
                           f"spreads of the reference's demonstrations (above {OTHER_EXERCISE_D:g}){guess}. "
                           "Compare it with the reference of the exercise it is")
    z = reference.z(f)
    score, method, dev = score_features(reference, f)
    K, Dn = reference.n_segments, len(reference.joint_names)
    N = f.U.shape[2]
    v = f.vector(reference.settings)
    dG = (v["amplitude"] - reference.mean["amplitude"]).reshape(K, Dn)
    zG = z["amplitude"].reshape(K, Dn)
    dS = v["shape"].reshape(K, Dn, N) - reference.mean["shape"].reshape(K, Dn, N)
    shape_rms = np.sqrt(np.sum(dS ** 2, axis=2))  # RMS over normalised time of the displacement difference [rad]
    zS = np.sqrt(np.mean(z["shape"].reshape(K, Dn, N) ** 2, axis=2))
    d_start = v["start"] - reference.mean["start"]
    devs: list[Deviation] = []
    per_dof = {}
    for d, jn in enumerate(reference.joint_names):
        per_dof[jn] = {
            "amplitude_difference_deg": [math.degrees(x) for x in dG[:, d]],
            "amplitude_z": zG[:, d].tolist(),
            "shape_rms_deg": [math.degrees(x) for x in shape_rms[:, d]],
            "shape_z": zS[:, d].tolist(),
            "start_difference_deg": math.degrees(d_start[d]),
            "start_z": float(z["start"][d]),
        }
        for k in range(K):
            if abs(zG[k, d]) > 2 and abs(math.degrees(dG[k, d])) >= 5:
                more = "more" if abs(v["amplitude"].reshape(K, Dn)[k, d]) > abs(
                    reference.mean["amplitude"].reshape(K, Dn)[k, d]) else "less"
                devs.append(Deviation(kind="amplitude", joint=jn, segment=k + 1, value=math.degrees(dG[k, d]),
                                      unit="deg", z=float(zG[k, d]),
                                      text=f"{_pretty(jn)} moves {abs(math.degrees(dG[k, d])):.0f} deg {more} than the "
                                           f"reference in {_segment_label(reference, k)}"))
            if zS[k, d] > 2 and math.degrees(shape_rms[k, d]) >= 3:
                devs.append(Deviation(kind="shape", joint=jn, segment=k + 1, value=math.degrees(shape_rms[k, d]),
                                      unit="deg", z=float(zS[k, d]),
                                      text=f"{_pretty(jn)} follows another course than the reference in "
                                           f"{_segment_label(reference, k)} (RMS {math.degrees(shape_rms[k, d]):.0f} "
                                           "deg apart over the segment)"))
        if abs(z["start"][d]) > 2 and abs(math.degrees(d_start[d])) >= 5:
            word = "higher" if d_start[d] > 0 else "lower"
            devs.append(Deviation(kind="start", joint=jn, segment=None, value=math.degrees(d_start[d]), unit="deg",
                                  z=float(z["start"][d]),
                                  text=f"the exercise starts with {_pretty(jn)} {abs(math.degrees(d_start[d])):.0f} deg "
                                       f"{word} than the reference's start posture"))
    per_segment = []
    ref_dur = np.exp(reference.mean["timing"])
    for k in range(K):
        ratio = float(f.duration_s[k] / ref_dur[k])
        per_segment.append({"segment": k + 1, "duration_s": float(f.duration_s[k]),
                            "reference_duration_s": float(ref_dur[k]), "ratio": ratio,
                            "timing_z": float(z["timing"][k]), "label": _segment_label(reference, k)})
        if abs(z["timing"][k]) > 2 and abs(ratio - 1) >= 0.15:
            word = "slower" if ratio > 1 else "faster"
            devs.append(Deviation(kind="timing", joint=None, segment=k + 1, value=ratio, unit="ratio",
                                  z=float(z["timing"][k]),
                                  text=f"{_segment_label(reference, k)} takes {f.duration_s[k]:.1f} s, "
                                       f"{abs(ratio - 1) * 100:.0f} % {word} than the reference's "
                                       f"{ref_dur[k]:.1f} s"))
    devs.sort(key=lambda x: -abs(x.z))
    return Comparison(score=float(np.clip(score, 0.0, 100.0)), deviation=float(dev), unsupervised_d=D,
                      method=method, reference_name=reference.name, per_dof=per_dof, per_segment=per_segment,
                      deviations=tuple(devs), features=f)


def recognition_distance(ref: Reference, f: Features) -> float:
    """Mean over :data:`RECOGNITION_GROUPS` of the RMS z-score of ``f`` (aligned, :meth:`Reference.align`)."""
    z = ref.z(f, RECOGNITION_GROUPS)
    return float(np.mean([np.sqrt(np.mean(z[g] ** 2)) for g in RECOGNITION_GROUPS]))


def classify(recording, references: Sequence[Reference]) -> tuple[Reference, float]:
    """The reference closest to ``recording`` by :func:`recognition_distance` (each reference's cyclic alignment).

    References whose joints the recording lacks, or whose segments it cannot hold, are skipped.

    Returns
    -------
    (Reference, float) — the nearest reference and its recognition distance.
    """
    best, best_d, reasons = None, math.inf, []
    for ref in references:
        try:
            f = features(recording, ref.n_segments, joint_names=ref.joint_names, settings=ref.settings)
        except TrainerError as exc:
            reasons.append(f"{ref.name}: {exc}")
            continue
        d = recognition_distance(ref, ref.align(f))
        if d < best_d:
            best, best_d = ref, d
    if best is None:
        raise TrainerError("no reference can be compared with this recording: " + "; ".join(reasons[:5]))
    return best, best_d


def trajectory_rmse(recording, references: Sequence, *, n_grid: int = 101) -> float:
    """Trajectory-space baseline: joint-angle RMSE [rad] to the nearest reference after time normalisation.

    Each execution (whole recording) is resampled onto ``n_grid`` points of normalised time, so a slower execution
    is compared sample by sample with the same phase of the reference (without it, any speed difference would be
    an error everywhere); angles are absolute (start posture counts, as a therapist sees it).

    Parameters
    ----------
    recording : Recording; references : sequence of Recording (same joints).
    """
    def norm(r):
        Q = np.asarray(r.select(recording.joint_names).angles_rad if r is not recording else r.angles_rad)
        x = np.linspace(0, 1, Q.shape[0])
        xs = np.linspace(0, 1, n_grid)
        return np.column_stack([np.interp(xs, x, Q[:, d]) for d in range(Q.shape[1])])

    q = norm(recording)
    return float(min(np.sqrt(np.mean((norm(r) - q) ** 2)) for r in references))


# ---------------------------------------------------------------------------------------------------------------
# files


def reference_to_dict(ref: Reference) -> dict:
    """The JSON object of a reference."""
    return {"format": REFERENCE_FORMAT, "version": REFERENCE_VERSION, "name": ref.name,
            "joint_names": list(ref.joint_names), "n_segments": ref.n_segments,
            "mean": {g: v.tolist() for g, v in ref.mean.items()},
            "spread": {g: v.tolist() for g, v in ref.spread.items()},
            "cyclic": ref.cyclic,
            "trajectory": ref.trajectory.tolist(),
            "direction": None if ref.direction is None else ref.direction.tolist(), "s_half": ref.s_half,
            "n_demos": ref.n_demos, "n_incorrect": ref.n_incorrect, "settings": ref.settings.to_dict(),
            "provenance": ref.provenance}


def reference_from_dict(data: dict, *, where: str = "reference") -> Reference:
    """Validate and build a reference from its JSON object."""
    if not isinstance(data, dict) or data.get("format") != REFERENCE_FORMAT:
        raise TrainerError(f"{where}: not a trainer reference (format {data.get('format') if isinstance(data, dict) else None!r}, "
                           f"expected {REFERENCE_FORMAT!r})")
    if data.get("version") != REFERENCE_VERSION:
        old = " (an older tfs wrote it; rebuild it with tfs compare --make-reference)" \
            if isinstance(data.get("version"), int) and data["version"] < REFERENCE_VERSION else ""
        raise TrainerError(f"{where}: unknown reference version {data.get('version')!r}{old}; this tfs reads "
                           f"{REFERENCE_VERSION}")
    try:
        settings = TrainerSettings.from_dict(data["settings"])
        names = tuple(data["joint_names"])
        K = int(data["n_segments"])
        D = len(names)
        N = PAPER.n_primitives
        sizes = {"shape": K * D * N, "amplitude": K * D, "start": D, "timing": K}
        n_design = sum(sizes.values()) + 2 * K * D  # _design: the z-scores, |z| of the goals, RMS z of the shape
        sizes["heading"] = K * D  # recognition only
        mean, spread = {}, {}
        for g in sizes:
            mean[g] = np.asarray(data["mean"][g], dtype=float)
            spread[g] = np.asarray(data["spread"][g], dtype=float)
            if mean[g].shape != (sizes[g],) or spread[g].shape != (sizes[g],):
                raise TrainerError(f"{where}: {g} must have {sizes[g]} values")
            if not (np.all(np.isfinite(mean[g])) and np.all(spread[g] > 0)):
                raise TrainerError(f"{where}: {g} holds non-finite means or non-positive spreads")
        direction = data.get("direction")
        if direction is not None:
            direction = np.asarray(direction, dtype=float)
            if direction.shape != (n_design,):
                raise TrainerError(f"{where}: direction must have {n_design} values")
            if not (isinstance(data.get("s_half"), (int, float)) and data["s_half"] > 0):
                raise TrainerError(f"{where}: a direction needs s_half > 0")
        return Reference(name=str(data["name"]), joint_names=names, n_segments=K, mean=mean, spread=spread,
                         trajectory=np.asarray(data["trajectory"], dtype=float), direction=direction,
                         s_half=data.get("s_half"), n_demos=int(data["n_demos"]),
                         n_incorrect=int(data.get("n_incorrect", 0)), settings=settings,
                         cyclic=bool(data.get("cyclic", False)),
                         provenance=dict(data.get("provenance", {})))
    except (KeyError, TypeError) as exc:
        raise TrainerError(f"{where}: malformed reference ({exc!r})") from None


def save_reference(ref: Reference, path: str | os.PathLike) -> Path:
    """Write ``ref`` as JSON."""
    return atomic_write(path, json.dumps(reference_to_dict(ref), allow_nan=False) + "\n")


def reference_from_model(model, *, name: str | None = None, settings: TrainerSettings = DEFAULT_TRAINER) -> Reference:
    """A one-demonstration reference from a fitted :class:`tfs.model.MovementModel` (its replayed plan)."""
    from .recording import Recording
    from .replay import replay

    plan = replay(model)
    rec = Recording(time_s=plan.time_s, joint_names=tuple(model.joint_names), angles_rad=plan.theta,
                    source=str(model.provenance.get("source", "<model>")))
    K = len(model.segments)
    return make_reference([rec], name=name or Path(str(model.provenance.get("source", "model"))).name,
                          n_segments=K, settings=settings)


def load_reference(path: str | os.PathLike) -> Reference:
    """Read a reference file, or a ``tfs fit`` model file (turned into a one-demonstration reference)."""
    p = str(path)
    try:
        data = load_json(p, what="reference file")
    except FileNotFoundError:
        raise TrainerError(f"{p}: reference file not found") from None
    except ValueError as exc:
        raise TrainerError(str(exc)) from None
    if isinstance(data, dict) and data.get("format") == "tfs-movement-model":
        from .model import model_from_dict

        model = model_from_dict(data, where=p)
        try:
            return reference_from_model(model, name=Path(p).stem)
        except (ValueError, RuntimeError) as exc:  # its replay failed: the message names the model file
            raise TrainerError(f"{p}: {exc}") from None
    return reference_from_dict(data, where=p)


def load_references(directory: str | os.PathLike) -> list[Reference]:
    """Every ``*.json`` reference (or model) in ``directory``, sorted by file name."""
    d = Path(directory)
    if not d.is_dir():
        raise TrainerError(f"{d}: not a directory of references")
    refs = [load_reference(p) for p in sorted(d.glob("*.json"))]
    if not refs:
        raise TrainerError(f"{d}: no *.json references; build them with `tfs compare --make-reference`")
    return refs


def plot_comparison(reference: Reference, comparison: Comparison, path: str | os.PathLike) -> Path:
    """PNG: per DOF, the recording and the reference mean on concatenated normalised segment time [deg]."""
    from .plotting import pyplot, save_figure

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
