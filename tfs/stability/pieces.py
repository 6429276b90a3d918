"""The exact stability decisions the fit needs for one piece, and the float screening that precedes them.

A piece j of a DOF runs
:math:`\\dot v_i = \\tau_i a(x_i) (-v_i + \\beta (G - x_i) + \\mu (\\theta_R - \\theta))` from the switch, with
G = goal - theta(switch), its own eps, tau bank, beta, mu and weights. Three closed loops, each decided on the
linearisation at its equilibrium (Lyapunov's indirect method):

* **blocked**: theta_R held at any angle. The Jacobian there is A(alpha) (:mod:`tfs.stability.exact`); the
  hold-free Lyapunov certificate (:func:`hold_free_certificate`) proves every hold at once.
  Where it is not found, :func:`interval_cover` decides the hold interval's alpha range itself: A(alpha) is affine
  in alpha, so one Lyapunov matrix checked exactly at both ends of a sub-interval proves all of it
  (:func:`tfs.stability.exact.check_interval_lyapunov`); the range is swept by such sub-intervals, chosen in
  floats and each checked exactly.
* **servo**: theta_R = q, :math:`\\ddot q = K_p (\\theta - q) - K_d \\dot q`; an exactly checked Lyapunov matrix,
  else Routh's count on the exact characteristic polynomial at the equilibrium x_i = G
  (:func:`servo_decision`).
* **computed torque**: theta_R = theta + e, :math:`\\ddot e = -K_d \\dot e - K_p e`. The linearisation is block
  triangular: its eigenvalues are those of e and of the unperturbed primitives,
  :math:`s^2 + d_i s + \\beta d_i` with :math:`d_i = \\tau_i a(G)` (:func:`computed_torque_rhp_counts`).

:func:`fit_piece_proved` is the safeguard of ``FitSettings(proved_pieces=True)``; the proofs package wraps the
same decisions into certificates (with the hold interval, evidence and witnesses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import SERVO_GAINS, ServoGains
from . import exact as X
from .search import interval_extent, propose_interval_P, search_hold_free_u

__all__ = ["PieceSystem", "HoldFreeCheck", "ServoDecision", "alpha_at_goal", "blocked_matrix", "servo_matrix",
           "blocked_stack", "hold_free_certificate", "servo_decision", "computed_torque_rhp_counts",
           "fit_piece_candidate", "fit_piece_proved", "PREFILTER_ALPHAS", "IntervalCover", "interval_cover", "interval_proved",
           "check_interval_cover", "INTERVAL_MAX_LEAVES", "INTERVAL_SHRINK_TRIES", "INTERVAL_SAFETY"]


@dataclass(frozen=True)
class PieceSystem:
    """The system one fitted piece runs, in the piece's displacement coordinates (theta = theta_switch + w.x).

    Attributes
    ----------
    weights : ndarray, shape (N,)
        w [-].
    tau : ndarray, shape (N,)
        Time constants [1/s].
    G : float
        Goal minus theta at the switch [rad].
    gamma : float
        [-].
    eps : float
        [rad^2].
    beta, mu : float
        [1/s].
    theta_switch_rad : float
        The plan's angle at the switch (absolute) [rad].
    hold_rad : tuple of float
        (lo, hi), the absolute angles the robot may be blocked at [rad].
    """

    weights: np.ndarray
    tau: np.ndarray
    G: float
    gamma: float
    eps: float
    beta: float
    mu: float
    theta_switch_rad: float
    hold_rad: tuple

    @classmethod
    def from_params(cls, weights, params, *, G: float, theta_switch_rad: float, hold_rad) -> "PieceSystem":
        """The system of a piece with ``weights`` and :class:`tfs.params.TFSParams` ``params``."""
        return cls(weights=np.asarray(weights, dtype=float), tau=np.asarray(params.tau, dtype=float), G=float(G),
                   gamma=params.gamma, eps=params.eps, beta=params.beta, mu=params.mu,
                   theta_switch_rad=float(theta_switch_rad), hold_rad=(float(hold_rad[0]), float(hold_rad[1])))


@dataclass(frozen=True)
class HoldFreeCheck:
    """The hold-free Lyapunov certificate of a piece's blocked loop.

    Attributes
    ----------
    u : ndarray, shape (N,)
        The float vector the certificate's Q(u) is built from (:func:`tfs.stability.exact.hold_free_Q`).
    ok : bool
        Whether the exact check holds: then the blocked loop is stable at every hold angle.
    evidence : dict
        The exact check's evidence (the failed condition when not ``ok``).
    """

    u: np.ndarray
    ok: bool
    evidence: dict


@dataclass(frozen=True)
class ServoDecision:
    """The exact decision of a piece's PD-servo loop.

    Attributes
    ----------
    lyapunov : bool
        An exactly checked Lyapunov matrix proves the loop's Jacobian Hurwitz.
    degree : int or None
        Degree of the characteristic polynomial Routh's count was taken on (None when ``lyapunov``).
    rhp_roots : int or None
        Its roots with positive real part (0: Hurwitz; None: a degenerate Routh array); 0 when ``lyapunov``.
    """

    lyapunov: bool
    degree: int | None
    rhp_roots: int | None

    @property
    def stable(self) -> bool:
        """Whether the loop is proved locally asymptotically stable."""
        return self.lyapunov or self.rhp_roots == 0


def alpha_at_goal(sys: PieceSystem):
    """The gain :math:`\\alpha = \\gamma + G^2 / (G^2 + \\epsilon)` at the equilibrium x_i = G, exact."""
    G = X.exact(sys.G)
    return X.exact(sys.gamma) + G * G / (G * G + X.exact(sys.eps))


def blocked_matrix(alpha: float, sys: PieceSystem) -> np.ndarray:
    """The blocked loop's Jacobian :math:`A(\\alpha) = [[0, I], [-\\alpha T K, -\\alpha T]]` in floats.

    Parameters
    ----------
    alpha : float
        The gain at the blocked equilibrium [-].
    sys : PieceSystem
        The piece.

    Returns
    -------
    ndarray, shape (2N, 2N)
    """
    n = sys.weights.size
    T = np.diag(sys.tau)
    K = sys.beta * np.eye(n) + sys.mu * np.outer(np.ones(n), sys.weights)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-alpha * T @ K, -alpha * T]])


def blocked_stack(alphas: np.ndarray, sys: PieceSystem) -> np.ndarray:
    """:func:`blocked_matrix` for every alpha of ``alphas`` (shape (M,)), stacked (M, 2N, 2N): the same floats,
    computed at once."""
    n = sys.weights.size
    K = sys.beta * np.eye(n) + sys.mu * np.outer(np.ones(n), sys.weights)
    at = alphas[:, None] * sys.tau[None, :]  # alpha tau_i, as (alpha T) @ K rounds it
    out = np.zeros((alphas.size, 2 * n, 2 * n))
    out[:, :n, n:] = np.eye(n)
    out[:, n:, :n] = -(at[:, :, None] * K[None])
    out[:, n:, n:] = -at[:, :, None] * np.eye(n)[None]
    return out


def servo_matrix(sys: PieceSystem, gains: ServoGains) -> np.ndarray:
    """The PD-servo loop's Jacobian at the equilibrium x_i = G, in floats, shape (2N + 2, 2N + 2)."""
    a = sys.gamma + sys.G**2 / (sys.G**2 + sys.eps)
    return X.servo_matrix_float(a, sys.weights, sys.tau, sys.beta, sys.mu, gains.kp_per_s2, gains.kd_per_s)


def hold_free_certificate(sys: PieceSystem) -> HoldFreeCheck | None:
    """The hold-free Lyapunov certificate of the blocked loop, checked exactly; None when none is found in floats."""
    u = search_hold_free_u(sys.weights, sys.tau, sys.beta, sys.mu)
    if u is None:
        return None
    Q = X.hold_free_Q(u, sys.weights, sys.tau, sys.beta, sys.mu)
    ok, evidence = X.check_hold_free(Q, sys.weights, sys.tau, sys.beta, sys.mu)
    return HoldFreeCheck(u=u, ok=ok, evidence=evidence)


def servo_decision(sys: PieceSystem, gains: ServoGains = SERVO_GAINS) -> ServoDecision:
    """The PD-servo loop decided exactly: a Lyapunov matrix, else Routh's count (module docstring)."""
    alpha = alpha_at_goal(sys)
    args = (sys.weights, sys.tau, sys.beta, sys.mu, gains.kp_per_s2, gains.kd_per_s)
    if X.servo_lyapunov_hurwitz(alpha, *args):
        return ServoDecision(lyapunov=True, degree=None, rhp_roots=0)
    cp = X.servo_charpoly(alpha, *args)
    return ServoDecision(lyapunov=False, degree=len(cp) - 1, rhp_roots=X.routh_rhp_count(cp))


def computed_torque_rhp_counts(sys: PieceSystem, gains: ServoGains = SERVO_GAINS) -> list:
    """Routh's counts of the computed-torque loop's factors (module docstring), exact.

    Returns
    -------
    list of int or None
        For :math:`s^2 + K_d s + K_p` and then each :math:`s^2 + d_i s + \\beta d_i`: its roots with positive
        real part (None: degenerate). All 0: the loop is locally asymptotically stable.
    """
    d = [X.exact(t) * alpha_at_goal(sys) for t in sys.tau]
    beta = X.exact(sys.beta)
    kp, kd = X.exact(gains.kp_per_s2), X.exact(gains.kd_per_s)
    quads = [[kp, kd, 1]] + [[beta * di, di, 1] for di in d]
    return [X.routh_rhp_count(q) for q in quads]


INTERVAL_MAX_LEAVES = 200
"""Sub-intervals tried at most per piece by :func:`interval_cover` (each proved one costs three exact
positive-definiteness checks of 2N x 2N rational matrices)."""
INTERVAL_SHRINK_TRIES = 6
"""Times a sub-interval the exact check rejects is shrunk (its upper end halved towards its lower end, in log
alpha) before the sweep gives up there."""
INTERVAL_SAFETY = 0.9
"""Fraction of the float estimate of a Lyapunov matrix's reach (:func:`tfs.stability.search.interval_extent`)
that a sub-interval uses on each side of its center."""


@dataclass(frozen=True)
class IntervalCover:
    """The alpha range of the blocked loop decided by sub-intervals (:func:`interval_cover`).

    Attributes
    ----------
    proved : list of (Fraction, Fraction, float)
        Sub-intervals (lo, hi) exact, ascending and chained, each with the center whose float Lyapunov matrix
        (:func:`tfs.stability.search.propose_interval_P`) was checked exactly on it.
    complete : bool
        Whether ``proved`` covers the whole range (then every alpha of it is Hurwitz).
    unstable_alpha : float or None
        An alpha of the range whose float spectrum has an eigenvalue with Re > 0 (a refutation to confirm
        exactly), when the sweep met one.
    stuck_at : Fraction or None
        Where the sweep stopped without covering the range (None when complete).
    checks : int
        Exact checks made.
    """

    proved: list
    complete: bool
    unstable_alpha: float | None
    stuck_at: object
    checks: int


def _max_re(alpha: float, sys: PieceSystem) -> float:
    return float(np.linalg.eigvals(blocked_matrix(alpha, sys)).real.max())


def _proposal(sys: PieceSystem, center: float, memo: dict | None = None):
    """(P, reach) proposed at ``center`` (:func:`tfs.stability.search.propose_interval_P` and
    :func:`tfs.stability.search.interval_extent`; either may be None), computed once per center in ``memo``."""
    if memo is not None and center in memo:
        return memo[center]
    P = propose_interval_P(center, sys.weights, sys.tau, sys.beta, sys.mu)
    out = (P, None if P is None else interval_extent(P, center, sys.weights, sys.tau, sys.beta, sys.mu))
    if memo is not None:
        memo[center] = out
    return out


def interval_proved(sys: PieceSystem, lo, hi, center: float, *, lo_hurwitz: bool = False,
                    exact: bool = True, memo: dict | None = None) -> bool:
    """Whether [lo, hi] (exact) is proved by the float Lyapunov matrix proposed at ``center``, checked exactly
    (:func:`tfs.stability.exact.check_interval_lyapunov`, grid checks only); False proves nothing (floats that
    already see the check fail skip it). ``lo_hurwitz``: A(lo) is already proved Hurwitz exactly (P > 0 then
    follows and is not checked). ``exact=False``: the float estimate alone (a plan, proves nothing). ``memo``:
    proposals already made (:func:`_proposal`)."""
    P, ext = _proposal(sys, float(center), memo)
    if P is None or ext is None or not ext[0] < float(lo) <= float(hi) < ext[1]:
        return False  # floats already say it fails: the exact check is not worth its time (False proves nothing)
    if not exact:
        return True
    ok, _ = X.check_interval_lyapunov([[X.exact(v) for v in row] for row in P], lo, hi, sys.weights, sys.tau,
                                      sys.beta, sys.mu, ldl_fallback=False, a_lo_hurwitz=lo_hurwitz)
    return ok


def interval_cover(sys: PieceSystem, a_lo, a_hi, *, max_leaves: int = INTERVAL_MAX_LEAVES) -> IntervalCover:
    """Decide A(alpha) Hurwitz over the exact range [a_lo, a_hi] by a sweep from a_lo: the next sub-interval
    [l, h] gets a center c > l whose float Lyapunov matrix reaches l (float estimate), h as far as it reaches
    (times :data:`INTERVAL_SAFETY`), and is checked exactly; a rejected one is shrunk. The float spectrum at l
    or c with an eigenvalue of Re > 0 stops the sweep with ``unstable_alpha``. Floats only choose; every
    sub-interval of ``proved`` passed the exact check.

    The sweep is first planned in floats alone: a range whose plan already needs more than ``max_leaves``
    sub-intervals, or stops, is returned as that plan (incomplete, with no sub-interval and no exact check), so
    the exact checks are spent only on ranges they can cover."""
    memo: dict = {}  # the proposals of the float plan serve the exact sweep: one Lyapunov solve per center
    plan = _sweep(sys, a_lo, a_hi, max_leaves=max_leaves, exact=False, memo=memo)
    if not plan.complete:
        return IntervalCover([], False, plan.unstable_alpha, plan.stuck_at, 0)
    return _sweep(sys, a_lo, a_hi, max_leaves=max_leaves, exact=True, memo=memo)


def _sweep(sys: PieceSystem, a_lo, a_hi, *, max_leaves: int, exact: bool, memo: dict) -> IntervalCover:
    """The sweep of :func:`interval_cover`; ``exact=False`` plans it in floats (proves nothing)."""
    a_lo, a_hi = X.exact(a_lo), X.exact(a_hi)
    proved, checks, l = [], 0, a_lo
    step = 1.05  # center / l, adapted to the reach found
    while True:
        lf = float(l)
        if _max_re(lf, sys) > 0:
            return IntervalCover(proved, False, lf, l, checks)
        found = None
        for _ in range(INTERVAL_SHRINK_TRIES + 2):
            c = lf * step if a_hi > l else lf
            c = min(c, float(a_hi))
            P, ext = _proposal(sys, c, memo)
            if ext is None:
                if _max_re(c, sys) > 0:
                    return IntervalCover(proved, False, c, l, checks)
                step = 1.0 + (step - 1.0) / 4
                continue
            reach_lo = c - INTERVAL_SAFETY * (c - ext[0])
            if reach_lo > lf and c > lf:  # the center is too far up to reach l: move it down
                step = 1.0 + (step - 1.0) / 2
                continue
            h = c + INTERVAL_SAFETY * (ext[1] - c)
            found = (c, h, c / lf if lf > 0 else step)
            break
        if found is None:
            return IntervalCover(proved, False, None, l, checks)
        c, h, ratio = found
        hi = a_hi if h >= float(a_hi) else X.exact(h)
        for _ in range(INTERVAL_SHRINK_TRIES):
            if checks >= max_leaves:
                return IntervalCover(proved, False, None, l, checks)
            checks += 1
            if interval_proved(sys, l, hi, c, lo_hurwitz=bool(proved), exact=exact, memo=memo):  # l ends the previous
                break
            hi = X.exact(float(np.sqrt(float(l) * float(hi))))  # shrink towards l (log alpha)
            if not hi > l:
                return IntervalCover(proved, False, None, l, checks)
        else:
            return IntervalCover(proved, False, None, l, checks)
        proved.append((l, hi, c))
        if hi >= a_hi:
            return IntervalCover(proved, True, None, None, checks)
        # next center about as far above the new l as this one's reach suggests
        step = max(1.0 + 1e-6, min(4.0, float(np.sqrt(max(h / c, 1.0) * max(ratio, 1.0)))))
        l = hi


def _covers(intervals, a_lo, a_hi) -> bool:
    """Whether the exact intervals, in order, chain from a_lo to a_hi without a gap (overlaps allowed)."""
    if not intervals or intervals[0][0] != a_lo or intervals[-1][1] != a_hi:
        return False
    return all(lo <= hi for lo, hi in intervals) and all(
        intervals[k][1] >= intervals[k + 1][0] for k in range(len(intervals) - 1))


def check_interval_cover(sys: PieceSystem, a_lo, a_hi, intervals) -> tuple[bool, str]:
    """Re-check a claimed cover of [a_lo, a_hi] (e.g. from a certificate's evidence) from scratch, exactly: the
    intervals ``(lo, hi, center)`` (lo, hi exact rationals or their strings 'p/q') chain from a_lo to a_hi, and
    each is proved by the Lyapunov matrix proposed at its center, checked exactly. Returns (ok, why not)."""
    from fractions import Fraction

    try:
        ivs = [(X.exact(Fraction(str(lo))), X.exact(Fraction(str(hi))), float(c)) for lo, hi, c in intervals]
    except (TypeError, ValueError, ZeroDivisionError) as exc:
        return False, f"unreadable interval: {exc}"
    if not _covers([(lo, hi) for lo, hi, _ in ivs], X.exact(a_lo), X.exact(a_hi)):
        return False, "the intervals do not cover the alpha range"
    prev = None
    for lo, hi, c in ivs:
        chained = prev is not None and prev[0] <= lo <= prev[1]  # lo proved Hurwitz by the previous interval
        if not (np.isfinite(c) and interval_proved(sys, lo, hi, c, lo_hurwitz=chained)):
            return False, f"no exactly checked Lyapunov matrix for [{lo}, {hi}]"
        prev = (lo, hi)
    return True, ""


PREFILTER_ALPHAS = (1e-3, 1e-1, 1e1, 1e3)
"""alpha values (times gamma) at which the fit's safeguard first looks at float eigenvalues: a piece unstable at
one of them has no hold-free certificate (it would be Hurwitz for every alpha > 0), so the exact steps are
skipped."""


def fit_piece_candidate(w, G: float, params, *, gains: ServoGains = SERVO_GAINS) -> bool:
    """The fit's float screening before the exact check; proves nothing itself.

    Parameters
    ----------
    w : array_like, shape (N,)
        Weights [-].
    G : float
        Goal displacement [rad].
    params : TFSParams
        The piece's parameters.
    gains : ServoGains
        The PD gains of the servo loop.

    Returns
    -------
    bool
        False when float eigenvalues rule the piece out (unstable at one of :data:`PREFILTER_ALPHAS` x gamma, or
        with the PD servo) or no hold-free certificate is found in floats; True means the exact check
        (:func:`fit_piece_proved`) is worth making.
    """
    sys = PieceSystem.from_params(w, params, G=G, theta_switch_rad=0.0, hold_rad=(0.0, 0.0))
    if sys.beta + sys.mu * float(np.sum(sys.weights)) <= 0:
        return False
    for J in [blocked_matrix(sys.gamma * a, sys) for a in PREFILTER_ALPHAS] + [servo_matrix(sys, gains)]:
        if np.linalg.eigvals(J).real.max() >= 0:
            return False
    return search_hold_free_u(sys.weights, sys.tau, sys.beta, sys.mu) is not None


def fit_piece_proved(w, G: float, params, *, gains: ServoGains = SERVO_GAINS) -> bool:
    """The fit's safeguard: whether the piece is proved stable in all three loops, exactly.

    The blocked case needs the hold-free certificate (every hold angle), so it does not depend on where the piece
    starts; the decisions are those ``tfs verify`` makes (float eigenvalues only rule pieces out early).

    Parameters
    ----------
    w : array_like, shape (N,)
        Weights [-].
    G : float
        Goal displacement [rad].
    params : TFSParams
        The piece's parameters.
    gains : ServoGains
        The PD gains of the servo and computed-torque loops.

    Returns
    -------
    bool
        True when the blocked, PD-servo and computed-torque loops are all proved.
    """
    if not fit_piece_candidate(w, G, params, gains=gains):
        return False
    sys = PieceSystem.from_params(w, params, G=G, theta_switch_rad=0.0, hold_rad=(0.0, 0.0))
    check = hold_free_certificate(sys)
    if check is None or not check.ok:
        return False
    return servo_decision(sys, gains).stable and all(c == 0 for c in computed_torque_rhp_counts(sys, gains))
