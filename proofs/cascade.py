"""The computed-torque cascade of a fitted model, N primitives per DOF: each primitive's V_i stays bounded when the
tracking error has finite energy, for every tau_i of every piece's bank, with the gains the simulation runs.

With computed torque and an exact model the tracking error e = theta_R - theta obeys the servo's linear ODE
``e'' = -Kd e' - Kp e`` (:data:`tfs.params.SERVO_GAINS`), and each primitive i of a piece, in y = x_i - G,
v = x_i', runs (the mu-coupling sees only e: theta_R - theta = e, so the primitives decouple)::

    y' = v,   v' = c (-v - beta y + u),   c = tau_i a(x_i),   u = mu e,   a(x) = gamma + x^2 / (G^2 + eps).

**Lemma (dissipation, exact in rationals).** With p = v + beta y and ``V_i = p^2 + beta^2 y^2``::

    V_i' = -2 (c - beta) p^2 - 2 beta^3 y^2 + 2 c p u  <=  -(c - beta) p^2 - 2 beta^3 y^2 + k u^2

(Young's inequality, 2 c p u <= (c - beta) p^2 + c^2 u^2 / (c - beta)) wherever c > beta, with any
k >= c^2 / (c - beta). Along the band B = {X_lo <= |x_i| <= X_hi}, c = tau_i a(x_i) lies in [c_lo, c_hi]
(a is even and increasing in |x|), and c^2/(c - beta) is convex in c, so k_i = max of its two end values
bounds it on B when c_lo > beta. Here X_hi = 2 |G| and X_lo^2 = max(0, (r beta / tau_min - gamma)(G^2 + eps)),
r = :data:`C_LO_REL` (so c >= r beta > beta on B for every tau_i >= tau_min; k_i is set by c_hi = tau_max a(2G),
some thousands, so r near 1 costs little).

**Which pieces it cannot cover.** c = tau_i a(x_i) must exceed beta on the band, and a(x) = gamma + x^2/(G^2 + eps)
is about x^2/eps for small moves: where tau_min a(G) <= r beta (|G| about sqrt(eps) or less, eps = 0.005 S^2) the
band is empty. When even tau_min a(G) <= beta, this V_i is no dissipation function near the goal for the slowest
primitive (its -2 (c - beta) p^2 term is >= 0); such a piece needs another quadratic (p = v + lambda y with a
c-dependent cross term), which is not built.

**Consequence.** If |y| <= Y' (a rational with X_lo <= |G| - Y', |G| + Y' <= X_hi, checked exactly) then x_i is
in B; V_i >= beta^2 y^2, so the sublevel {V_i < beta^2 Y'^2} lies in B. Hence, from any time t0 with
V_i(t0) + k_i mu^2 int_t0^inf e^2 < beta^2 Y'^2, the state never leaves B (at a first exit V_i would reach
beta^2 Y'^2, but V_i(t) <= V_i(t0) + k_i mu^2 int e^2 before it), V_i stays bounded by that sum, and
int (p^2 + y^2) < inf with a bounded derivative gives y, v -> 0 (Barbalat). The error energy is finite for every
initial error: int_0^inf e^2 = xi0^T W xi0, W > 0 the exact solution of ``A_e^T W + W A_e = -diag(1, 0)``.

The statement is semi-local: it covers the approach to the goal within B (the energy thresholds
E_i = beta^2 Y'^2 / (k_i mu^2) are in the evidence), not the start of a movement from x = 0 (a = gamma there,
c may be < beta). A piece whose band is empty (G^2 small against eps) is counted as not covered, and the model's
obligation is then OPEN with those pieces named.
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

from tfs.params import SERVO_GAINS, ServoGains

from .obligations import Certificate, Verdict, tool_versions

__all__ = ["error_energy_matrix", "piece_cascade", "cascade_certificate", "C_LO_REL"]

C_LO_REL = Fraction(9, 8)
"""The band keeps c = tau_i a(x_i) >= C_LO_REL beta (any value > 1 makes the lemma hold; k_i <= c^2/(c - beta)
grows as it nears 1 only at c_lo, where c_lo^2/(c_lo - beta) = 10.1 beta is far below the c_hi end)."""


def _q(v) -> Fraction:
    return v if isinstance(v, Fraction) else Fraction(float(v))


def error_energy_matrix(gains: ServoGains = SERVO_GAINS) -> tuple[list, bool]:
    """W with ``A_e^T W + W A_e = -diag(1, 0)``, A_e = [[0, 1], [-Kp, -Kd]], exact, and whether W > 0 (then
    int_0^inf e^2 dt = xi0^T W xi0 for the initial error xi0 = (e, e'))."""
    kp, kd = _q(gains.kp_per_s2), _q(gains.kd_per_s)
    # entries: -2 Kp w12 = -1, w11 - Kd w12 - Kp w22 = 0, 2 (w12 - Kd w22) = 0
    w12 = 1 / (2 * kp)
    w22 = w12 / kd
    w11 = kd * w12 + kp * w22
    W = [[w11, w12], [w12, w22]]
    A = [[0, 1], [-kp, -kd]]
    res = [[sum(A[k][i] * W[k][j] + W[i][k] * A[k][j] for k in range(2)) for j in range(2)] for i in range(2)]
    ok = res == [[-1, 0], [0, 0]] and w11 > 0 and w11 * w22 - w12 * w12 > 0
    return W, ok


def piece_cascade(sys) -> tuple[bool, dict]:
    """The lemma of the module docstring for one piece (:class:`tfs.stability.pieces.PieceSystem`), every tau_i
    of its bank, exact. Returns (covered, evidence: Y', the smallest k_i-threshold E_i, or why not)."""
    G, eps, gam = abs(_q(sys.G)), _q(sys.eps), _q(sys.gamma)
    beta, mu = _q(sys.beta), _q(sys.mu)
    taus = sorted({_q(t) for t in sys.tau})
    if not (beta > 0 and mu >= 0 and taus[0] > 0 and G > 0):
        return False, {"why": "needs beta > 0, mu >= 0, tau > 0 and G != 0"}
    d = G * G + eps
    x_lo2 = max(Fraction(0), (C_LO_REL * beta / taus[0] - gam) * d)
    x_hi = 2 * G
    if not x_lo2 < G * G:
        return False, {"why": f"empty band: a(G) tau_min <= {float(C_LO_REL):g} beta (G^2 small against eps)"}
    y = Fraction(float(G) - math.sqrt(float(x_lo2))) * Fraction(999, 1000)
    y = min(y, G)
    if not (y > 0 and (G - y) ** 2 >= x_lo2 and G + y <= x_hi):
        return False, {"why": "no rational Y' inside the band"}
    a_lo, a_hi = gam + x_lo2 / d, gam + x_hi * x_hi / d
    ks = []
    for t in taus:
        c_lo, c_hi = t * a_lo, t * a_hi
        if not c_lo >= C_LO_REL * beta:
            return False, {"why": f"c_lo = tau a(X_lo) < {float(C_LO_REL):g} beta at tau = {float(t):g}"}
        ks.append(max(c * c / (c - beta) for c in (c_lo, c_hi)))
    level = beta * beta * y * y
    e_min = level / (max(ks) * mu * mu) if mu > 0 else None
    return True, {"Y_rad": float(y), "level": float(level), "k_max": float(max(ks)),
                  "energy_threshold_rad2s": None if e_min is None else float(e_min)}


def cascade_certificate(systems, *, gains: ServoGains = SERVO_GAINS) -> Certificate:
    """The model's computed-torque cascade obligation over its pieces (``(where, PieceSystem)`` pairs)."""
    t0 = time.perf_counter()
    W, w_ok = error_energy_matrix(gains)
    covered, uncovered, thresholds = 0, [], []
    n = 0
    for where, sys in systems:
        n += 1
        ok, ev = piece_cascade(sys)
        if ok:
            covered += 1
            if ev["energy_threshold_rad2s"] is not None:
                thresholds.append(ev["energy_threshold_rad2s"])
        else:
            uncovered.append(f"{where}: {ev['why']}")
    verdict = Verdict.PROVED if w_ok and n and covered == n else Verdict.OPEN
    ev = {"Kp": gains.kp_per_s2, "Kd": gains.kd_per_s, "error_energy_W": [[str(v) for v in r] for r in W],
          "W_positive_definite": w_ok, "pieces": n, "pieces_covered": covered,
          "smallest_energy_threshold_rad2s": min(thresholds, default=None),
          "not_covered": uncovered[:20], "not_covered_count": len(uncovered)}
    if verdict is Verdict.OPEN:
        ev["reason"] = f"{len(uncovered)} of {n} pieces not covered" if w_ok else "W is not positive definite"
    return Certificate(
        obligation_id="T2.computed_torque_cascade", verdict=verdict, evidence=ev, witness=None,
        method="exact: dissipation inequality of V_i = (v + beta y)^2 + beta^2 y^2 on a band around the goal, "
               "every tau_i of every piece (proofs.cascade); error energy by an exact Lyapunov equation",
        assumptions=("computed torque with an exact model: e'' = -Kd e' - Kp e",
                     "semi-local: the approach to the goal within the band X_lo <= |x_i| <= 2 |G|"),
        tool_versions=tool_versions(), wall_time_s=time.perf_counter() - t0, expected=Verdict.PROVED,
        statement=(f"under computed torque (Kp = {gains.kp_per_s2:g}, Kd = {gains.kd_per_s:g}), every primitive "
                   f"of {covered} of {n} pieces has V_i(t) <= V_i(t0) + k_i mu^2 int e^2 within its band, and "
                   "the error energy int e^2 is finite"))
