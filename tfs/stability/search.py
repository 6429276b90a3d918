"""The float search for the hold-free Lyapunov certificate's vector u (:mod:`tfs.stability.exact` checks it).

The certificate's matrices Q(u), Q T + T Q and Q T K are linear in u; a u that makes the last two positive
definite in floats is proposed here, and only the exact check decides.
"""

from __future__ import annotations

import numpy as np

__all__ = ["search_hold_free_u", "LYAPUNOV_GUESS_ALPHAS", "propose_interval_P", "interval_extent"]


def _float_basis(w, tau, beta, mu):
    n = len(w)
    T = np.diag(tau)
    K = beta * np.eye(n) + mu * np.outer(np.ones(n), w)
    dt = tau[None, :] - tau[:, None]
    np.fill_diagonal(dt, 1.0)
    fams = [[], [], []]
    for k in range(n):
        u = np.zeros(n)
        u[k] = 1.0
        Q = mu * (np.outer(w, u) - np.outer(u, w)) / (beta * dt)
        np.fill_diagonal(Q, 0.0)
        np.fill_diagonal(Q, (u - Q @ tau) / tau)
        M3 = Q @ T @ K
        for f, M in zip(fams, (Q, Q @ T + T @ Q, 0.5 * (M3 + M3.T))):
            f.append(M)
    return [np.array(f) for f in fams]


def _float_margin_ok(u, fams) -> bool:
    for fam in fams[1:]:  # Q T + T Q and Q T K (Q > 0 follows)
        M = np.tensordot(u, fam, axes=1)
        lam = np.linalg.eigvalsh(0.5 * (M + M.T))
        if not lam[0] > 1e-12 * max(1.0, abs(lam[-1])):
            return False
    return True


LYAPUNOV_GUESS_ALPHAS = (1.0, 0.1, 10.0)
"""alpha values whose Lyapunov matrix of A(alpha) proposes u (its v-block times alpha is Q's candidate)."""


def _lyapunov_guess(w, tau, beta, mu, fams):
    from scipy.linalg import solve_continuous_lyapunov

    n = w.size
    T = np.diag(tau)
    K = beta * np.eye(n) + mu * np.outer(np.ones(n), w)
    for a in LYAPUNOV_GUESS_ALPHAS:
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-a * T @ K, -a * T]])
        if np.linalg.eigvals(A).real.max() >= 0:
            continue
        try:
            P = solve_continuous_lyapunov(A.T, -np.eye(2 * n))
        except (ValueError, np.linalg.LinAlgError):
            continue
        u = a * P[n:, n:] @ tau
        if np.all(np.isfinite(u)) and _float_margin_ok(u, fams):
            return u
    return None


def search_hold_free_u(w, tau, beta, mu, *, max_iter: int = 10) -> np.ndarray | None:
    """A float u for which the hold-free certificate's matrices are positive definite in floats, or None.

    u = w first (positive weights); then u = Q0 T 1 with Q0 = alpha x the velocity block of the Lyapunov matrix of
    A(alpha) at a few alpha; then Kelley's cutting planes on max_u min_m lambda_min(M_m(u)) / scale_m with
    trace Q(u) = 1 (an LP per iteration, scipy's HiGHS). The exact check decides; this only proposes.
    """
    from scipy.optimize import linprog

    w = np.asarray(w, dtype=float)
    tau = np.asarray(tau, dtype=float)
    n = w.size
    if np.all(w > 0):
        return w.copy()
    if n < 2 or np.unique(tau).size < n:
        return None
    fams = _float_basis(w, tau, beta, mu)
    guess = _lyapunov_guess(w, tau, beta, mu, fams)
    if guess is not None:
        return guess
    scales = [1.0, 2.0 * float(tau.max()), float(tau.max()) * (beta + mu * abs(float(w.sum())))]
    trace = np.array([np.trace(M) for M in fams[0]])
    cuts_A, cuts_b = [], []
    for m, fam in enumerate(fams):  # start: every diagonal entry >= t
        for i in range(n):
            cuts_A.append(np.concatenate([-fam[:, i, i] / scales[m], [1.0]]))
            cuts_b.append(0.0)
    bound = 1e3 * max(1.0, float(np.abs(w).max()))
    for _ in range(max_iter):
        res = linprog(c=np.concatenate([np.zeros(n), [-1.0]]), A_ub=np.array(cuts_A), b_ub=np.array(cuts_b),
                      A_eq=np.concatenate([trace, [0.0]])[None, :], b_eq=[1.0],
                      bounds=[(-bound, bound)] * n + [(None, 1.0)], method="highs")
        if not res.success:
            return None
        u = res.x[:n]
        if res.x[n] <= 0:
            return None  # the LP relaxation already has no positive margin: infeasible
        worst = True
        for m, fam in enumerate(fams):
            M = np.tensordot(u, fam, axes=1)
            lam, vec = np.linalg.eigh(0.5 * (M + M.T))
            if lam[0] <= 1e-12 * max(1.0, abs(lam[-1])):
                worst = False
                for k in range(min(3, n)):
                    if lam[k] > 0:
                        break
                    v = vec[:, k]
                    cuts_A.append(np.concatenate([-np.einsum("i,kij,j->k", v, fam, v) / scales[m], [1.0]]))
                    cuts_b.append(0.0)
        if worst:
            return u
    return None


def _blocked_parts_float(w, tau, beta, mu):
    n = w.size
    T = np.diag(tau)
    K = beta * np.eye(n) + mu * np.outer(np.ones(n), w)
    A0 = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    A1 = np.block([[np.zeros((n, n)), np.zeros((n, n))], [-T @ K, -T]])
    return A0, A1


def propose_interval_P(center: float, w, tau, beta, mu) -> np.ndarray | None:
    """A float symmetric P proposed as a common Lyapunov matrix of A(alpha) for alpha near ``center``: the
    solution of ``A(c)^T P + P A(c) = -I``, scaled to max |P_ij| = 1; None when A(c) is not Hurwitz in floats or
    the solve fails. The exact check (:func:`tfs.stability.exact.check_interval_lyapunov`) decides; this only
    proposes."""
    from scipy.linalg import solve_continuous_lyapunov

    w = np.asarray(w, dtype=float)
    tau = np.asarray(tau, dtype=float)
    n = w.size
    A0, A1 = _blocked_parts_float(w, tau, beta, mu)
    A = A0 + float(center) * A1
    if not np.all(np.isfinite(A)) or np.linalg.eigvals(A).real.max() >= 0:
        return None
    try:
        P = solve_continuous_lyapunov(A.T, -np.eye(2 * n))
    except (ValueError, np.linalg.LinAlgError):
        return None
    P = 0.5 * (P + P.T)
    top = float(np.abs(P).max())
    if not np.isfinite(top) or top == 0:
        return None
    return P / top


def interval_extent(P: np.ndarray, center: float, w, tau, beta, mu) -> tuple[float, float] | None:
    """The alpha interval around ``center`` on which ``-(A(alpha)^T P + P A(alpha))`` is positive definite in
    floats (it is affine in alpha: the generalised eigenvalues of (M1, M(center)) bound it); None when it is not at
    the center. A float estimate to choose sub-intervals; proves nothing."""
    from scipy.linalg import eigh

    A0, A1 = _blocked_parts_float(np.asarray(w, dtype=float), np.asarray(tau, dtype=float), beta, mu)
    M0 = -(A0.T @ P + P @ A0)
    M1 = -(A1.T @ P + P @ A1)
    Mc = M0 + center * M1
    try:
        if np.linalg.eigvalsh(Mc)[0] <= 0:
            return None
        nu = eigh(M1, Mc, eigvals_only=True)  # M(a) = Mc + (a - c) M1 > 0 iff 1 + (a - c) nu_k > 0 for all k
    except (ValueError, np.linalg.LinAlgError):
        return None
    lo = center - (1.0 / nu.max() if nu.max() > 0 else np.inf)
    hi = center + (1.0 / -nu.min() if nu.min() < 0 else np.inf)
    return lo, hi
