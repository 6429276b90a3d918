r"""The fixed representation of one execution (:func:`features`).

A comparison needs the same structure for every execution, so each one is cut into the *reference's* number of
segments K and every segment is fitted per DOF by one mixture of the paper's N = 20 primitives:

1. **Cuts** (:func:`speed_minima_cuts`): the K - 1 deepest local minima of the joint-speed norm
   :math:`\lVert\dot\theta\rVert` (Savitzky-Golay velocity), at least ``min_segment_s`` apart and from the ends.
   When the paper's zero-velocity rule (:func:`tfs.segmentation.segment`) finds exactly K - 1 cuts these are the
   same points (both keep the slowest minimum of a conflict); it does not give a fixed K alone (a pause at the
   apex, a start while still moving). A recording with fewer than K - 1 usable minima is refused
   (:class:`~tfs.trainer.settings.TrainerError`): it cannot hold the reference's segments.
2. **Time normalisation per segment**: the segment is resampled onto ``n_grid`` points of normalised time
   :math:`s \in [0, 1]`, and the bank is the paper's run over a nominal ``nominal_s`` second: for a segment of
   duration T the bank ``TFSParams.time_scaled(nominal_s / T)`` (tau, beta, mu scaled together). The weights
   then describe *shape*, independent of speed; the durations are kept as separate timing features, so the same
   exercise done 30 % slower is reported as timing, not as another shape.
3. **Scale-invariant gain**: :math:`\epsilon = 0.005\,G^2` (:mod:`tfs.model`): the normalised primitives
   :math:`\hat x_i = x_i / G` do not depend on G, so one basis serves every DOF and segment.
4. **Fit in displacement-weighted coordinates** :math:`u_i = G w_i` [rad]: the plan of a segment is

   .. math:: \theta(s) = \theta_{start} + \sum_i u_i \hat x_i(s), \qquad \sum_i u_i = G .

   This is :func:`tfs.learning.fit_constrained`'s problem written in u (identical for :math:`G \ne 0`: the ridge
   :math:`\lambda \lVert w - 1/N \rVert^2` with :math:`\lambda` relative to the regressors' scale, proportional
   to :math:`G^2`, is :math:`\lambda' \lVert u - G/N \rVert^2`); it stays finite for a DOF that barely moves,
   where w = u / G is meaningless. Target: position plus ``velocity_weight`` times velocity (normalised time),
   ridge ``ridge_rel``: weights stable enough to be features.

Features: ``U`` (K, D, N) in the metric of the basis (``U @ L.T`` with :math:`L^T L` the Gram matrix of
:math:`\hat x`, so a Euclidean distance between them is the RMS difference of the fitted displacement over
normalised time, in rad), ``G`` (K, D) the goals [rad], ``start`` (D,) the start posture [rad], and the log
segment durations (K,).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from scipy.signal import find_peaks

from ..learning import null_space_basis, primitive_regressors, savgol_velocity
from ..params import PAPER
from .settings import DEFAULT_TRAINER, TrainerError, TrainerSettings

__all__ = ["Basis", "basis", "fit_displacement_weights", "speed_minima_cuts", "Features", "features"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Basis:
    """The normalised primitives on the grid of normalised time and the fit operator built on them.

    Parameters
    ----------
    X : ndarray, shape (n_grid, N)
        Normalised primitives :math:`\\hat x_i(s)` (goal G = 1) over :math:`s \\in [0, 1]`.
    V : ndarray, shape (n_grid, N)
        Their derivatives with respect to s.
    A : ndarray, shape (2 n_grid, N)
        The regressors of the fit target: ``X`` stacked on ``velocity_weight * V``.
    op : ndarray, shape (N, 2 n_grid)
        The constrained ridge solution operator: :math:`u = u_0 + \\mathrm{op}\\,(b - A u_0)`.
    L : ndarray, shape (N, N)
        Upper Cholesky factor of the Gram matrix :math:`X^T X / n_{grid}` (the shape metric).
    """

    X: np.ndarray
    V: np.ndarray
    A: np.ndarray
    op: np.ndarray
    L: np.ndarray


_BASIS_CACHE: dict = {}


def basis(settings: TrainerSettings = DEFAULT_TRAINER) -> Basis:
    """The :class:`Basis` of ``settings`` (computed once per grid, bank and fit weights, then cached; read-only).

    Parameters
    ----------
    settings : TrainerSettings
        ``n_grid``, ``nominal_s``, ``eps_rel``, ``ridge_rel`` and ``velocity_weight`` define the basis.

    Returns
    -------
    Basis
        The primitives of a ``nominal_s``-second movement on ``n_grid`` samples, and the fit operator.
    """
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
        _BASIS_CACHE[key] = Basis(X=X, V=V, A=A, op=op, L=L)
    return _BASIS_CACHE[key]


def fit_displacement_weights(q, qd, *, settings: TrainerSettings = DEFAULT_TRAINER) -> np.ndarray:
    """Constrained ridge fit of one segment in :math:`u = G w` coordinates on the normalised grid.

    Parameters
    ----------
    q : ndarray, shape (n_grid, D)
        Angles [rad] on normalised time :math:`s \\in [0, 1]`.
    qd : ndarray, shape (n_grid, D)
        :math:`dq/ds` [rad per unit normalised time].
    settings : TrainerSettings
        Grid, bank and fit weights (:func:`basis`).

    Returns
    -------
    ndarray, shape (D, N)
        :math:`u_i = G w_i` [rad]; ``U.sum(axis=1) == q[-1] - q[0]``.
    """
    b_ = basis(settings)
    N = b_.X.shape[1]
    dq = q - q[0]
    G = dq[-1]
    a = settings.velocity_weight
    b = np.vstack([dq, a * qd])  # (2 n_grid, D)
    u0 = np.outer(np.ones(N) / N, G)  # (N, D)
    return (u0 + b_.op @ (b - b_.A @ u0)).T


def speed_minima_cuts(theta_dot, n_segments: int, rate_hz: float, *, min_segment_s: float, where: str = "recording"):
    """Boundaries of ``n_segments`` segments at the deepest minima of the joint-speed norm.

    Parameters
    ----------
    theta_dot : ndarray, shape (T, D)
        Velocities [rad/s].
    n_segments : int
        K, the number of segments to cut.
    rate_hz : float
        Sampling rate [Hz].
    min_segment_s : float
        Smallest distance of a cut from another cut and from the ends [s].
    where : str
        Names the recording in error messages.

    Returns
    -------
    ndarray of int, shape (n_segments + 1,)
        Sample indices, first 0, last T - 1.

    Raises
    ------
    TrainerError
        The recording is too short, or has fewer than K - 1 usable speed minima.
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

    Parameters
    ----------
    joint_names : tuple of str
        The D DOFs, in order.
    U : ndarray, shape (K, D, N)
        Displacement-weighted weights :math:`u = G w` [rad] per segment and DOF.
    G : ndarray, shape (K, D)
        Goal displacement per segment [rad].
    start : ndarray, shape (D,)
        Start posture [rad].
    duration_s : ndarray, shape (K,)
        Segment durations [s].
    trajectory : ndarray, shape (K, n_grid, D)
        The angles on normalised time per segment [rad].
    cuts_s : ndarray, shape (K + 1,)
        Segment boundaries from the recording's first sample [s] (of the recording as cut, before any
        :meth:`shifted`).
    shift : int
        The segment of the recording (as cut) that is segment 1 here (:meth:`shifted`; 0 as recorded).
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
        """K, the number of segments."""
        return int(self.G.shape[0])

    def weights(self) -> np.ndarray:
        """The mixture weights :math:`w = u / G`, shape (K, D, N); NaN where :math:`|G| < 10^{-6}` rad (undefined)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            w = self.U / self.G[..., None]
        return np.where(np.abs(self.G[..., None]) < 1e-6, np.nan, w)

    def vector(self, settings: TrainerSettings = DEFAULT_TRAINER) -> dict:
        """The feature groups as flat vectors.

        Parameters
        ----------
        settings : TrainerSettings
            Defines the Gram metric of the shape (:func:`basis`).

        Returns
        -------
        dict of str to ndarray
            ``shape`` (U in the Gram metric), ``amplitude`` (G), ``start``, ``timing`` (log durations) and
            ``heading`` (unit vector of each segment's goal displacement, used for recognition), after the
            normalisations the settings ask for (``speed_free``, ``posture_free``, ``range_free``).
        """
        L = basis(settings).L
        nrm = np.linalg.norm(self.G, axis=1, keepdims=True)
        scale = max(float(np.sqrt(np.mean(self.G ** 2))), 1e-6) if settings.range_free else 1.0
        timing = np.log(self.duration_s)
        if settings.speed_free:
            timing = timing - timing.mean()
        start = np.zeros_like(self.start) if settings.posture_free else self.start.copy()
        return {"shape": (self.U @ L.T).ravel() / scale, "amplitude": self.G.ravel() / scale, "start": start,
                "timing": timing, "heading": (self.G / np.maximum(nrm, 1e-6)).ravel()}

    def shifted(self, j: int) -> "Features":
        """The same execution started at its segment ``j`` (cyclic shift of the segments; 0: itself).

        For a closed cycle (out and back) this is the exercise started from the other end: the start posture
        becomes the posture at the j-th cut (``start + sum of the first j goals``).

        Parameters
        ----------
        j : int
            The segment that becomes the first (taken modulo K).

        Returns
        -------
        Features
        """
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
    recording : tfs.recording.Recording
        ``angles_rad`` (T, D) at a uniform rate.
    n_segments : int
        K, the number of segments to cut (the reference's).
    joint_names : sequence of str, optional
        The DOFs to use, in this order (default all of the recording's).
    settings : TrainerSettings
        Grid, bank, fit weights and the shortest segment.

    Returns
    -------
    Features

    Raises
    ------
    TrainerError
        Missing joints, a recording without movement, or one too short for K segments.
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
    return Features(joint_names=names, U=np.array(U), G=np.array(G), start=Q[cuts[0]].copy(),
                    duration_s=np.array(dur), trajectory=np.array(traj), cuts_s=cuts / rate)
