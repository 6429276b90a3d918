"""What stability still holds with a coupling term: an input-to-state bound for a bounded input, exact.

With the coupling term C of eq. 1 (:func:`tfs.dynamics.coupled_dof_function`) each primitive of a piece, in
y = x - G, v = x', sees one input u = mu (theta_R - theta) + C::

    y' = v,   v' = k (-v - beta y + u),   k = tau a(x) >= tau gamma > 0,   a(x) = gamma + x^2 / (G^2 + eps)

**Lemma (exact).** With V the paper's eq. 5 and delta = tau gamma / 2, W = V + delta y v satisfies the identity

    W' = -k [(1 - delta/k) v^2 + delta y v + delta beta y^2] + k u (v + delta y)

(checked in sympy on the tape of the coupled CasADi graph, every parameter symbolic). Because k >= 2 delta,
the bracket is >= Q(z) = v^2/2 + delta y v + delta beta y^2 (positive definite, checked exactly), so W' < 0
outside the set {Q(z) <= u_max |v + delta y|}, for every input with |u(t)| <= u_max. That set is two ellipses;
rational bounds |y| <= Y, |v| <= Vb on it are checked exactly without square roots, W <= w* there (a rational
upper bound of eq. 5's quartic), and W >= L(y) with L(y) >= c2 y^2, c2 = beta tau c1 / (12 (G^2 + eps))
- delta^2 / 2 > 0, c1 = 6 gamma eps + (2/3 + 6 gamma) G^2 (the bracket of eq. 5 is >= c1), and the quartic
lower bound of the bracket for |y| >= 4|G|/3; Y_ult with L > w* beyond it is certified exactly. Any
0 < delta <= tau gamma / 2 works; a few are tried and the smallest Y_ult kept.

**Consequence (ISS-like).** For every input with |u(t)| <= u_max, every primitive's W(t) <= max(W(0), w*),
and W enters {W <= w* + eta} for every eta > 0 in finite time: |x_i - G| stays within the level set of max(W(0), w*) always, and
limsup |x_i - G| <= b_i(u_max) = Y_ult, b_i(0) = 0; the plan then stays within sum_i |w_i| b_i of
the piece's goal. This holds globally in the state, for any time-varying input, for each piece while it runs.

**What it covers.** u = C exactly when theta_R = theta (the plan alone, or a robot that tracks exactly); with the
robot, u = mu e + C, so |u| <= mu e_max + C_max for a tracking error bounded by e_max (under computed torque with
an exact model and no saturation, e'' = -Kd e' - Kp e, independent of the plan, :mod:`proofs.cascade`). **Not
covered:** torque saturation, the switch between pieces (each piece restarts from the plan's state: the bound
is per piece), the bound on e itself under coupling when the model is not exact, and the plan-only zero-order
hold of :meth:`tfs.replay.Planner.step` with ``theta_R=None`` (the held plan angle adds mu |theta'| h to u).
The bound is conservative (a Lyapunov level set, with the slow gain tau gamma of the start region): it is a
guarantee, not an estimate of the deflection, which for a constant input is u / beta.
"""

from __future__ import annotations

import functools
import math
import time
from fractions import Fraction

import numpy as np
import sympy as sp

from tfs.dynamics import coupled_dof_function, lyapunov_V

from .obligations import Certificate, Verdict, tool_versions
from .tape import replay

__all__ = ["lyapunov_identity", "primitive_iss_bound", "iss_certificate", "model_iss_certificate"]


def _q(v) -> Fraction:
    return v if isinstance(v, Fraction) else Fraction(float(v))


@functools.lru_cache(maxsize=None)
def lyapunov_identity() -> bool:
    """Whether W' equals the lemma's right-hand side identically (sympy, every parameter symbolic), on the tape
    of :func:`tfs.dynamics.coupled_dof_function` with one primitive and theta_R replaced by the input."""
    x, v, G, C, tau, gam, eps, beta, mu, u = sp.symbols("x v G C tau gamma eps beta mu u")
    # one primitive, w = 1, so theta = x; theta_R = x + (u - C)/mu makes mu (theta_R - theta) + C = u
    xd, vd, _, _ = replay(coupled_dof_function(1), [x, v, 1, G, x + (u - C) / mu, C, tau, gam, eps, beta, mu])
    xd, vd = xd[0], vd[0]
    delta = tau * gam / 2
    Vf = lyapunov_V(x, v, G, tau, gam, eps, beta)
    W = Vf + delta * (x - G) * v
    Wdot = sp.diff(W, x) * xd + sp.diff(W, v) * vd
    k = tau * (gam + x**2 / (G**2 + eps))
    y = x - G
    rhs = -k * ((1 - delta / k) * v**2 + delta * y * v + delta * beta * y**2) + k * u * (v + delta * y)
    return sp.simplify(sp.together(Wdot - rhs)) == 0


def _ellipse_extent(M, ell, u, axis) -> Fraction:
    """A rational Y >= max |z[axis]| over {z : z^T M z <= u |ell . z|}, checked exactly (no square root).

    The set is the union over s = +-1 of the ellipses (z - z0)^T M (z - z0) <= q0, z0 = s u M^-1 ell / 2,
    q0 = z0^T M z0; an ellipse lies in |z[axis]| <= Y iff Y >= |z0[axis]| and (Y - |z0[axis]|)^2 >= q0 (M^-1)_aa.
    """
    (a, b), (_, c) = M
    det = a * c - b * b
    inv = [[c / det, -b / det], [-b / det, a / det]]
    z0 = [u * (inv[0][0] * ell[0] + inv[0][1] * ell[1]) / 2, u * (inv[1][0] * ell[0] + inv[1][1] * ell[1]) / 2]
    q0 = a * z0[0] ** 2 + 2 * b * z0[0] * z0[1] + c * z0[1] ** 2
    need = q0 * inv[axis][axis]
    y = Fraction(abs(float(z0[axis])) + math.sqrt(float(need))) * Fraction(1000001, 1000000) + Fraction(1, 10**15)
    while not (y >= abs(z0[axis]) and (y - abs(z0[axis])) ** 2 >= need):
        y *= 2
    return y


def _level_extent(w_star, c2, c4, g43) -> Fraction:
    """A rational Y with L(y) > w_star for every |y| > Y, where L(y) >= c2 y^2 and, for |y| >= g43,
    L(y) >= (c4 (|y| - g43)^2 + c2) y^2 (increasing there): the smaller of the two certified values."""
    best = None
    if c2 > 0:
        y = Fraction(math.sqrt(float(w_star / c2))) * Fraction(1000001, 1000000) + Fraction(1, 10**15)
        while not c2 * y * y > w_star:
            y *= 2
        best = y
    lo, hi = float(g43), float(best) if best is not None else float(g43) + 1e6
    if c4 > 0 and hi > lo:
        f = lambda t: (float(c4) * (t - lo) ** 2 + float(c2)) * t * t - float(w_star)  # noqa: E731
        a, b = lo, hi
        for _ in range(200):
            m = 0.5 * (a + b)
            a, b = (m, b) if f(m) <= 0 else (a, m)
        y = Fraction(b) * Fraction(1000001, 1000000)
        if y >= g43 and (c4 * (y - g43) ** 2 + c2) * y * y > w_star and (best is None or y < best):
            best = y
    return best


def primitive_iss_bound(tau, gamma, eps, beta, G, u_max) -> dict:
    """The lemma's constants for one primitive, exact in rationals (module docstring).

    Parameters
    ----------
    tau, gamma, eps, beta : float
        The primitive's parameters ([1/s], [-], [rad^2], [1/s]).
    G : float
        The piece's goal displacement [rad].
    u_max : float
        The bound on |u| = |mu (theta_R - theta) + C| [rad/s].

    Returns
    -------
    dict
        ``ok`` (every inequality holds), ``delta``, ``Y`` and ``Vb`` (bounds of |y|, |v| where W' >= 0 is
        possible), ``w_star``, and ``ultimate_rad`` (the certified bound b(u_max) on limsup |x - G|, a float
        rounded up); the smallest over a few delta <= tau gamma / 2.
    """
    tau, gam, eps, beta, G, u = (_q(v) for v in (tau, gamma, eps, beta, G, u_max))
    if not (tau > 0 and gam > 0 and eps > 0 and beta > 0 and u >= 0):
        return {"ok": False, "why": "needs tau, gamma, eps, beta > 0 and u_max >= 0"}
    d = G * G + eps
    c1 = 6 * gam * eps + (Fraction(2, 3) + 6 * gam) * G * G
    kv = beta * tau / (12 * d)
    best = None
    top = tau * gam / 2
    for delta in sorted({top} | {top * Fraction(1, 2 ** k) for k in range(1, 6)} | {min(top, Fraction(1, 2))}):
        M = [[Fraction(1, 2), delta / 2], [delta / 2, delta * beta]]
        if not (M[0][0] * M[1][1] - M[0][1] ** 2 > 0):
            continue
        if u == 0:
            Y = Vb = Fraction(0)
        else:
            Vb = _ellipse_extent(M, (1, delta), u, 0)
            Y = _ellipse_extent(M, (1, delta), u, 1)
        w_star = Vb * Vb / 2 + delta * Y * Vb + kv * (3 * Y * Y + 8 * abs(G) * Y + 6 * gam * eps
                                                      + 6 * G * G * (gam + 1)) * Y * Y
        c2 = kv * c1 - delta * delta / 2
        if not c2 > 0:
            continue
        yu = Fraction(0) if w_star == 0 else _level_extent(w_star, c2, 3 * kv, Fraction(4, 3) * abs(G))
        if yu is None:
            continue
        if best is None or yu < best["Y_ult"]:
            best = {"ok": True, "delta": delta, "Y": Y, "Vb": Vb, "w_star": w_star, "Y_ult": yu,
                    "ultimate_rad": 0.0 if yu == 0 else math.nextafter(float(yu), math.inf)}
    return best if best is not None else {"ok": False, "why": "no delta gives a quadratic lower bound of W"}


def iss_certificate(systems, u_max: float) -> Certificate:
    """The ISS-like obligation ``T2.coupled_iss`` for pieces under inputs bounded by ``u_max`` [rad/s].

    Parameters
    ----------
    systems : iterable
        ``(where, PieceSystem)`` pairs (:class:`tfs.stability.pieces.PieceSystem`: weights, tau, G, gamma, eps,
        beta), e.g. from :func:`proofs.pieces.model_piece_systems`.
    u_max : float
        Bound on |mu (theta_R - theta) + C| [rad/s] (e.g. a coupling's bound when theta_R = theta).

    Returns
    -------
    Certificate
        PROVED when the identity holds and every primitive of every piece has its constants; the evidence holds
        the largest plan bound sum_i |w_i| b_i over the pieces [rad].
    """
    t0 = time.perf_counter()
    ident = lyapunov_identity()
    n, bad, worst, worst_where = 0, [], 0.0, None
    for where, sys in systems:
        n += 1
        bounds = []
        for tau in sys.tau:
            res = primitive_iss_bound(tau, sys.gamma, sys.eps, sys.beta, sys.G, u_max)
            if not res["ok"]:
                bad.append(f"{where}: {res['why']}")
                break
            bounds.append(res["ultimate_rad"])
        else:
            plan = float(np.sum(np.abs(np.asarray(sys.weights, dtype=float)) * np.asarray(bounds)))
            if plan > worst:
                worst, worst_where = plan, where
    verdict = Verdict.PROVED if ident and n and not bad else Verdict.OPEN
    ev = {"identity": ident, "pieces": n, "u_max_rad_per_s": float(u_max), "largest_plan_bound_rad": worst,
          "largest_at": worst_where, "not_covered": bad[:20]}
    return Certificate(
        obligation_id="T2.coupled_iss", verdict=verdict, evidence=ev, witness=None,
        method="exact: W = V + delta y v, identity in sympy on the coupled graph's tape, rational "
               "bounds per primitive (proofs.coupling)",
        assumptions=(f"|mu (theta_R - theta) + C| <= {float(u_max):g} rad/s throughout",
                     "per piece: the bound restarts at every switch", "no torque saturation"),
        tool_versions=tool_versions(), wall_time_s=time.perf_counter() - t0, expected=Verdict.PROVED,
        statement=(f"every primitive of {n - len(bad)} of {n} pieces, under any input |u| <= {float(u_max):g} rad/s, "
                   f"stays bounded and ends within b_i(u) of its goal; the plan within {worst:.3g} rad"))


def model_iss_certificate(model, u_max: float) -> Certificate:
    """:func:`iss_certificate` over every piece of a movement model, each with the G it runs
    (:func:`proofs.pieces.model_piece_systems`).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The model.
    u_max : float
        The input bound [rad/s].

    Returns
    -------
    Certificate
        ``T2.coupled_iss`` for the model.
    """
    from .pieces import model_piece_systems

    return iss_certificate(((f"piece[segment {k}, {name}, {j}]", sys) for k, name, j, sys in
                            model_piece_systems(model)), u_max)
