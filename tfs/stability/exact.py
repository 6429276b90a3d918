"""Exact (rational) decisions about the linearisation of one fitted piece: characteristic polynomials, Routh's
count of right-half-plane roots, and a Lyapunov certificate that holds for every hold angle at once.

Notation (one DOF, N primitives, weights w, time constants T = diag(tau), K = beta I + mu 1 w^T). With the robot
blocked at theta_R = h, the equilibrium is x_i = c = (beta G + mu h) / (beta + mu sum w) and the Jacobian of the
graph there is (the proofs package checks this on the CasADi tape)::

    A(alpha) = [[0, I], [-alpha T K, -alpha T]],      alpha = gamma + c^2 / (G^2 + eps) > 0,

so the hold enters only through alpha. Its characteristic polynomial, by the matrix determinant lemma
(q_i(s) = s^2 + d_i s + beta d_i, d_i = alpha tau_i)::

    p(s) = prod_i q_i(s) + mu sum_i w_i d_i prod_{j != i} q_j(s).

With a PD servo q'' = Kp (theta - q) - Kd q' (theta_R = q) and r(s) = s^2 + Kd s + Kp, at alpha = gain(G)::

    p(s) = r(s) prod_i q_i(s) + mu (s^2 + Kd s) sum_i w_i d_i prod_{j != i} q_j(s).

Every number is an exact rational (gmpy2's ``mpq`` when gmpy2 is installed, else :class:`fractions.Fraction`:
the same values, gmpy2 is only faster): a float parameter is taken at its exact binary value (the number the
stepper computes with).

The hold-free certificate. For a symmetric Q > 0 with Q T K symmetric, Q T K > 0 and Q T + T Q > 0,
``V = 1/2 x^T (Q T K) x + 1/(2 alpha) v^T Q v`` gives ``V' = -1/2 v^T (Q T + T Q) v`` for every alpha > 0, and
V' = 0 forces v = 0 and then x = 0 (K is invertible): A(alpha) is Hurwitz for every alpha > 0, i.e. for every hold
angle. Q T K symmetric fixes Q's off-diagonal from u = Q T 1: ``Q_ij = mu (w_i u_j - u_i w_j) / (beta (tau_j -
tau_i))``, ``Q_ii = (u_i - sum_{j != i} Q_ij tau_j) / tau_i``; u = w gives Q = diag(w / tau), the certificate of
positive weights. u is searched in floats (:func:`tfs.stability.search.search_hold_free_u`); the check is exact.

The interval certificate. A(alpha) = A0 + alpha A1 is affine in alpha (A0 = [[0, I], [0, 0]],
A1 = [[0, 0], [-T K, -T]]), so for one symmetric P the matrix ``M(alpha) = -(A(alpha)^T P + P A(alpha)) =
M0 + alpha M1`` is affine too: P > 0, M(a) > 0 and M(b) > 0 give M(alpha) > 0 for every alpha of [a, b] (a convex
combination of positive definite matrices), so ``V = z^T P z`` decreases strictly along every A(alpha) of the
interval and each is Hurwitz (:func:`check_interval_lyapunov`). P is proposed in floats
(:func:`tfs.stability.search.propose_interval_P`) and taken as the exact dyadic rationals it is; the check is exact.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Sequence

import numpy as np

from .search import search_hold_free_u


try:  # exact rationals and integers in C; the same values as Fraction and int
    from gmpy2 import gcd as _gmp_gcd, mpq as _rational, mpz as _int

    def _gcd(a, b):
        return _int(_gmp_gcd(a, b))
except ImportError:  # pragma: no cover - gmpy2 is a dependency, Fraction is the fallback
    from math import gcd as _gcd

    _rational = Fraction

__all__ = ["exact", "blocked_charpoly", "servo_charpoly", "routh_rhp_count", "hold_free_Q", "check_hold_free",
           "search_hold_free_u", "positive_definite", "ldl_pivots", "NotPositiveDefinite", "servo_matrix_float",
           "servo_lyapunov_hurwitz", "blocked_lyapunov_parts", "check_interval_lyapunov"]


class NotPositiveDefinite(ValueError):
    """A symmetric matrix that :func:`ldl_pivots` cannot factor with positive pivots; the message says where."""


def ldl_pivots(Q: list[list[Fraction]]) -> list[Fraction]:
    """Exact LDL^T pivots of a symmetric matrix.

    The SOS certificate checker of the proofs package keeps its own copy of this elimination on purpose: it
    imports the standard library only, so that the trusted checker stays small and independent of the core.

    Parameters
    ----------
    Q : list of list of Fraction
        A square matrix of exact rationals.

    Returns
    -------
    list of Fraction
        The pivots, every one > 0 (Q is then positive definite).

    Raises
    ------
    NotPositiveDefinite
        When Q is not symmetric or a pivot is <= 0.
    """
    n = len(Q)
    A = [row[:] for row in Q]
    for i in range(n):
        for j in range(n):
            if A[i][j] != A[j][i]:
                raise NotPositiveDefinite(f"Gram matrix not symmetric at ({i}, {j})")
    pivots = []
    for kk in range(n):
        d = A[kk][kk]
        if d <= 0:
            raise NotPositiveDefinite(f"Gram matrix not positive definite: pivot {kk} is {d}")
        pivots.append(d)
        for i in range(kk + 1, n):
            if A[i][kk]:
                f = A[i][kk] / d
                for j in range(kk + 1, n):
                    if A[kk][j]:
                        A[i][j] -= f * A[kk][j]
    return pivots


def exact(value) -> Fraction:
    """The exact rational value of a number (a float's binary value; Fractions and ints unchanged)."""
    if isinstance(value, _rational):
        return value
    if isinstance(value, Fraction):
        return _rational(value.numerator, value.denominator)
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return _rational(int(value))
    return _rational(float(value))


def _mul(a: list, b: list) -> list:
    """Product of polynomials given by ascending coefficients."""
    out = [_rational(0)] * (len(a) + len(b) - 1)
    for i, ai in enumerate(a):
        if ai:
            for j, bj in enumerate(b):
                out[i + j] += ai * bj
    return out


def _div_monic_quadratic(p: list, b1: Fraction, b0: Fraction) -> list:
    """p / (s^2 + b1 s + b0) for a p that it divides exactly (ascending coefficients)."""
    n = len(p) - 1
    rem = list(p)
    out = [_rational(0)] * (n - 1)
    for k in range(n, 1, -1):
        c = rem[k]
        out[k - 2] = c
        rem[k - 1] -= c * b1
        rem[k - 2] -= c * b0
    if rem[0] or rem[1]:
        raise ArithmeticError("the quadratic does not divide the product")
    return out


def _mixture_parts(alpha: Fraction, w: Sequence[Fraction], tau: Sequence[Fraction], beta: Fraction):
    """(prod_i q_i, sum_i w_i d_i prod_{j != i} q_j) as ascending coefficient lists."""
    quads = [(alpha * t, beta * alpha * t) for t in tau]  # q_i = s^2 + d_i s + beta d_i
    prod = [_rational(1)]
    for d, bd in quads:
        prod = _mul(prod, [bd, d, _rational(1)])
    coupled = [_rational(0)] * (len(prod) - 2)
    for wi, (d, bd) in zip(w, quads):
        others = _div_monic_quadratic(prod, d, bd)
        f = wi * d
        for k, c in enumerate(others):
            coupled[k] += f * c
    return prod, coupled


def blocked_charpoly(alpha, w, tau, beta, mu) -> list:
    """Ascending coefficients of det(s I - A(alpha)) for the blocked robot (module docstring), exact."""
    alpha, beta, mu = exact(alpha), exact(beta), exact(mu)
    prod, coupled = _mixture_parts(alpha, [exact(x) for x in w], [exact(t) for t in tau], beta)
    return [p + mu * (coupled[k] if k < len(coupled) else 0) for k, p in enumerate(prod)]


def servo_charpoly(alpha, w, tau, beta, mu, kp, kd) -> list:
    """Ascending coefficients of the PD-servo loop's characteristic polynomial (module docstring), exact."""
    alpha, beta, mu, kp, kd = (exact(v) for v in (alpha, beta, mu, kp, kd))
    prod, coupled = _mixture_parts(alpha, [exact(x) for x in w], [exact(t) for t in tau], beta)
    a = _mul([kp, kd, _rational(1)], prod)
    b = _mul([_rational(0), kd, _rational(1)], coupled)
    return [a[k] + mu * (b[k] if k < len(b) else 0) for k in range(len(a))]


def _int_of(v):
    return v.numerator if v.denominator == 1 else int(v)


def _integer_row(values) -> list:
    """Rationals scaled by one positive factor into coprime integers (signs kept)."""
    den = 1
    for v in values:
        den = den * v.denominator // _gcd(den, v.denominator)
    ints = [_int_of(v * den) for v in values]
    g = 0
    for i in ints:
        g = _gcd(g, i)
    return [i // g for i in ints] if g > 1 else ints


def routh_rhp_count(coeffs_ascending: Sequence) -> int | None:
    """Number of roots with positive real part of a real polynomial with a positive leading coefficient, by
    Routh's array in exact arithmetic; None when a first-column entry is zero (a degenerate array: roots on or
    symmetric about the imaginary axis; the caller decides such a point otherwise). 0 means Hurwitz.

    Each row is kept as coprime integers times a positive factor (the signs, and so the count, are Routh's):
    ``next_j = sign(c0) (c0 p_(j+1) - p0 c_(j+1))`` for the rows p (previous) and c (current).
    """
    a = [exact(c) for c in reversed(list(coeffs_ascending))]  # descending
    if a[0] <= 0:
        raise ValueError("routh_rhp_count needs a positive leading coefficient")
    n = len(a) - 1
    width = n // 2 + 1
    prev = _integer_row(a[0::2] + [_rational(0)] * (width - len(a[0::2])))
    cur = _integer_row(a[1::2] + [_rational(0)] * (width - len(a[1::2])))
    first = [prev[0], cur[0]]
    for _ in range(n - 1):
        if cur[0] == 0:
            return None
        c0, p0 = cur[0], prev[0]
        sgn = 1 if c0 > 0 else -1
        nxt = [sgn * (c0 * prev[j + 1] - p0 * cur[j + 1]) for j in range(width - 1)] + [0]
        g = 0
        for v in nxt:
            g = _gcd(g, v)
        if g > 1:
            nxt = [v // g for v in nxt]
        prev, cur = cur, nxt
        first.append(cur[0])
    first = first[: n + 1]
    if any(f == 0 for f in first):
        return None
    return sum(1 for x, y in zip(first, first[1:]) if (x > 0) != (y > 0))


def _bareiss_positive_definite(A: list) -> bool:
    """True when the symmetric integer matrix A has every leading principal minor > 0 (Sylvester), by Bareiss's
    fraction-free elimination (the k-th pivot is the k-th leading minor; every division is exact): python-flint's
    fmpz_mat.fflu in C when installed (a row swap there means a vanishing leading minor: False), else in Python."""
    try:
        import flint
    except ImportError:  # pragma: no cover - python-flint is a dependency
        flint = None
    n = len(A)
    if flint is not None and n:
        P, _, _, U = flint.fmpz_mat([[int(v) for v in row] for row in A]).fflu()
        if P != flint.fmpz_mat(n, n, [1 if i == j else 0 for i in range(n) for j in range(n)]):
            return False
        return all(U[k, k] > 0 for k in range(n))
    A = [list(row) for row in A]
    prev = 1
    for k in range(n):
        p = A[k][k]
        if p <= 0:
            return False
        for i in range(k + 1, n):
            aik = A[i][k]
            row_i, row_k = A[i], A[k]
            for j in range(k + 1, n):
                row_i[j] = (row_i[j] * p - aik * row_k[j]) // prev
        prev = p
    return True


def _grid_positive_definite(M: list, bits: int) -> bool:
    """M > 0 shown through its rounding to the grid 2^-bits max|M_ij|: M = Mr + E with ||E||_2 <= ||E||_F <= rho
    (bounded exactly), and Mr - rho I > 0 by Bareiss on integers (Weyl: then M > 0). False proves nothing."""
    n = len(M)
    top = max(abs(float(v)) for row in M for v in row)
    if not math.isfinite(top) or top == 0:
        return False
    scale = 2 ** (bits - math.frexp(top)[1])  # integers of about ``bits`` bits
    Mi = [[_int_of(_rational(round(v * scale))) for v in row] for row in M]
    err2 = _rational(0)
    for i in range(n):
        for j in range(n):
            e = M[i][j] * scale - Mi[i][j]
            err2 += e * e
    rho = int(math.isqrt(int(err2) + 1)) + 1  # rho^2 > err2, in grid units
    return _bareiss_positive_definite([[Mi[i][j] - (rho if i == j else 0) for j in range(n)] for i in range(n)])


def positive_definite(M: list, *, ldl_fallback: bool = True) -> tuple[bool, str]:
    """(True, '') when the symmetric rational matrix M is positive definite, else (False, why); exact.

    First by a congruence of M times its common denominator to a diagonally dominant integer matrix
    (:mod:`tfs.stability.definite`), then through its rounding to an integer grid and an exact bound on the rounding;
    when that margin is too
    small, by exact LDL^T in rationals (skipped with ``ldl_fallback=False``: then False may also mean 'margin too
    small for the grid'; True is exact either way)."""
    n = len(M)
    if any(M[i][j] != M[j][i] for i in range(n) for j in range(i)):
        return False, "not symmetric"
    from .definite import rational_congruence_positive_definite

    fast = rational_congruence_positive_definite(M)
    if fast is True:
        return True, ""
    if fast is False:
        return False, "an integer vector z has z^T M z <= 0"
    if _grid_positive_definite(M, 32) or _grid_positive_definite(M, 64) or _grid_positive_definite(M, 160):
        return True, ""
    if not ldl_fallback:
        return False, "no grid margin (exact LDL^T not tried)"
    try:
        ldl_pivots(M)
    except NotPositiveDefinite as exc:
        return False, str(exc)
    return True, ""


def hold_free_Q(u, w, tau, beta, mu) -> list:
    """The matrix Q(u) of the hold-free certificate (module docstring), exact; u, w, tau of length N."""
    u, w, tau = ([exact(x) for x in seq] for seq in (u, w, tau))
    beta, mu = exact(beta), exact(mu)
    n = len(w)
    Q = [[_rational(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            if i != j:
                if tau[j] == tau[i]:
                    raise ValueError("the hold-free certificate needs distinct time constants")
                Q[i][j] = mu * (w[i] * u[j] - u[i] * w[j]) / (beta * (tau[j] - tau[i]))
    for i in range(n):
        Q[i][i] = (u[i] - sum(Q[i][j] * tau[j] for j in range(n) if j != i)) / tau[i]
    return Q


def check_hold_free(Q: list, w, tau, beta, mu) -> tuple[bool, dict]:
    """Check the hold-free certificate exactly: Q symmetric, Q T K symmetric, Q T + T Q > 0 and Q T K > 0 (Q > 0
    follows, by Lyapunov's theorem for the Hurwitz -T).

    Returns (ok, evidence); evidence names the failed condition when not ok."""
    w, tau = [exact(x) for x in w], [exact(t) for t in tau]
    beta, mu = exact(beta), exact(mu)
    n = len(w)
    if any(Q[i][j] != Q[j][i] for i in range(n) for j in range(n)):
        return False, {"failed": "Q is not symmetric"}
    QT = [[Q[i][j] * tau[j] for j in range(n)] for i in range(n)]
    QT1 = [sum(row) for row in QT]
    QTK = [[beta * QT[i][j] + mu * QT1[i] * w[j] for j in range(n)] for i in range(n)]
    if any(QTK[i][j] != QTK[j][i] for i in range(n) for j in range(n)):
        return False, {"failed": "Q T K is not symmetric"}
    damping = [[QT[i][j] + QT[j][i] for j in range(n)] for i in range(n)]
    # Q > 0 follows from Q T + T Q > 0: -T is Hurwitz, and (-T) Q + Q (-T) < 0 forces Q > 0 (Lyapunov's theorem)
    for name, M in (("Q T + T Q", damping), ("Q T K", QTK)):
        ok, why = positive_definite(M)
        if not ok:
            return False, {"failed": f"{name} is not positive definite ({why})"}
    return True, {"conditions": "Q T + T Q, Q T K positive definite (exact LDL^T), so Q too; Q T K symmetric"}


def servo_matrix_float(alpha: float, w, tau, beta, mu, kp, kd) -> np.ndarray:
    """The PD-servo loop's Jacobian (state x, v, q, q'; module docstring) in floats."""
    w, tau = np.asarray(w, dtype=float), np.asarray(tau, dtype=float)
    n = w.size
    T = np.diag(tau)
    K = beta * np.eye(n) + mu * np.outer(np.ones(n), w)
    J = np.zeros((2 * n + 2, 2 * n + 2))
    J[:n, n:2 * n] = np.eye(n)
    J[n:2 * n, :n] = -alpha * T @ K
    J[n:2 * n, n:2 * n] = -alpha * T
    J[n:2 * n, 2 * n] = alpha * mu * tau
    J[2 * n, 2 * n + 1] = 1.0
    J[2 * n + 1, :n] = kp * w
    J[2 * n + 1, 2 * n:] = (-kp, -kd)
    return J


def servo_lyapunov_hurwitz(alpha, w, tau, beta, mu, kp, kd) -> bool:
    """True when a Lyapunov matrix proves the PD-servo Jacobian J Hurwitz, exactly: P (the float solution of
    J^T P + P J = -I, taken as the exact dyadic it is) > 0 and -(J^T P + P J) > 0 in rationals. False proves
    nothing (the caller then counts roots with Routh)."""
    from scipy.linalg import solve_continuous_lyapunov

    from .definite import servo_lyapunov_exact

    if servo_lyapunov_exact(alpha, w, tau, beta, mu, kp, kd):  # the same check in integers (python-flint)
        return True
    n = len(w)
    Jf = servo_matrix_float(float(alpha), w, tau, float(beta), float(mu), float(kp), float(kd))
    try:
        Pf = solve_continuous_lyapunov(Jf.T, -np.eye(2 * n + 2))
    except (ValueError, np.linalg.LinAlgError):
        return False
    Pf = 0.5 * (Pf + Pf.T)
    if not np.all(np.isfinite(Pf)):
        return False
    P = [[exact(v) for v in row] for row in Pf]
    alpha, beta, mu, kp, kd = (exact(v) for v in (alpha, beta, mu, kp, kd))
    w, tau = [exact(v) for v in w], [exact(v) for v in tau]
    m = 2 * n + 2
    # columns of J, using its structure: x_l, v_l, q, q'
    PJ = [[_rational(0)] * m for _ in range(m)]
    for i in range(m):
        Pi = P[i]
        r = sum((Pi[n + k] * tau[k] for k in range(n)), _rational(0))  # sum_k P_i,(n+k) tau_k
        for l in range(n):
            PJ[i][l] = -alpha * (beta * tau[l] * Pi[n + l] + mu * w[l] * r) + kp * w[l] * Pi[2 * n + 1]
            PJ[i][n + l] = Pi[l] - alpha * tau[l] * Pi[n + l]
        PJ[i][2 * n] = alpha * mu * r - kp * Pi[2 * n + 1]
        PJ[i][2 * n + 1] = Pi[2 * n] - kd * Pi[2 * n + 1]
    M = [[-(PJ[i][j] + PJ[j][i]) for j in range(m)] for i in range(m)]
    return positive_definite(P)[0] and positive_definite(M)[0]


def blocked_lyapunov_parts(P: list, w, tau, beta, mu) -> tuple[list, list]:
    """(M0, M1) with ``-(A(alpha)^T P + P A(alpha)) = M0 + alpha M1`` for the blocked Jacobian (module docstring),
    exact; P a symmetric 2N x 2N matrix of rationals (state order x, v)."""
    w, tau = [exact(x) for x in w], [exact(t) for t in tau]
    beta, mu = exact(beta), exact(mu)
    n = len(w)
    m = 2 * n
    X0 = [[_rational(0)] * m for _ in range(m)]  # P A0
    X1 = [[_rational(0)] * m for _ in range(m)]  # P A1
    for i in range(m):
        Pi = P[i]
        r = sum((Pi[n + k] * tau[k] for k in range(n)), _rational(0))  # sum_k P_i,(n+k) tau_k
        for l in range(n):
            X0[i][n + l] = Pi[l]
            X1[i][l] = -(beta * tau[l] * Pi[n + l] + mu * w[l] * r)
            X1[i][n + l] = -tau[l] * Pi[n + l]
    M0 = [[-(X0[i][j] + X0[j][i]) for j in range(m)] for i in range(m)]
    M1 = [[-(X1[i][j] + X1[j][i]) for j in range(m)] for i in range(m)]
    return M0, M1


def check_interval_lyapunov(P: list, a_lo, a_hi, w, tau, beta, mu, *, ldl_fallback: bool = True,
                            a_lo_hurwitz: bool = False) -> tuple[bool, dict]:
    """Check exactly that P proves A(alpha) Hurwitz for every alpha of [a_lo, a_hi] (module docstring: P symmetric,
    P > 0, M0 + a_lo M1 > 0 and M0 + a_hi M1 > 0). Returns (ok, evidence); evidence names the failed condition.
    ``ldl_fallback`` is passed to :func:`positive_definite` (False: faster, and may reject a valid P).
    ``a_lo_hurwitz``: the caller has already proved A(a_lo) Hurwitz exactly (e.g. a_lo lies in a sub-interval
    proved before); then P > 0 is not checked, it follows (Lyapunov's theorem: A Hurwitz and A^T P + P A < 0
    give P = int_0^inf e^(A^T t) M e^(A t) dt > 0)."""
    a_lo, a_hi = exact(a_lo), exact(a_hi)
    m = len(P)
    if m != 2 * len(w) or any(len(row) != m for row in P):
        return False, {"failed": "P has the wrong shape"}
    if not 0 < a_lo <= a_hi:
        return False, {"failed": "the interval is not 0 < a_lo <= a_hi"}
    P = [[exact(v) for v in row] for row in P]
    if any(P[i][j] != P[j][i] for i in range(m) for j in range(i)):
        return False, {"failed": "P is not symmetric"}
    ok, why = (True, "") if a_lo_hurwitz else positive_definite(P, ldl_fallback=ldl_fallback)
    if not ok:
        return False, {"failed": f"P is not positive definite ({why})"}
    M0, M1 = blocked_lyapunov_parts(P, w, tau, beta, mu)
    for name, a in (("a_lo", a_lo), ("a_hi", a_hi)):
        ok, why = positive_definite([[M0[i][j] + a * M1[i][j] for j in range(m)] for i in range(m)],
                                    ldl_fallback=ldl_fallback)
        if not ok:
            return False, {"failed": f"-(A^T P + P A) is not positive definite at {name} ({why})"}
    return True, {"conditions": "P > 0, -(A(a)^T P + P A(a)) > 0 at both ends (exact), affine in alpha between"}
