"""Which paper-level certificate covers which fitted piece: the scaling transfer, checked.

A tier-1 certificate is about one primitive with the paper's constants (gamma, eps, beta[, mu], a tau range). A
fitted piece runs other constants: eps = eps_rel S^2 (floored) and a bank time-scaled by k (tau, beta, mu all
times k). With x_p(t) = S x(k t), v_p(t) = S k v(k t), G_p = S G, theta_R and theta scaled by S::

    f_x(p) = S k f_x,    f_v(p) = S k^2 f_v     (eps_p = S^2 eps, tau_p = k tau, beta_p = k beta, mu_p = k mu)

(:func:`scaling_obligation` checks this on the CasADi tape for all values). So a certificate for every real G
and tau in [lo, hi] at (gamma, eps, beta) covers each primitive of a piece with the same gamma, beta_p = k beta
and tau_i / k in [lo, hi], whatever its eps (S = sqrt(eps_p / eps) > 0). The piece's numbers are read as the
certificates' are (:func:`proofs.tier0.exact_param`: the shortest decimal of each double), so a bank whose
time-scaled tau_min rounds below k tau_lo is not covered: without the robot (theta_R = theta) the
primitives decouple, so the piece's unperturbed motion is globally asymptotically stable. Certificates for one
primitive in a closed loop (computed torque, PD servo) cover a piece only where the loop decouples the same way
and the gains match after the time scaling (Kp_p = k^2 Kp, Kd_p = k Kd); they are reported with the count of
pieces they cover, never as a verdict about the model.
"""

from __future__ import annotations

import functools
from fractions import Fraction

import sympy as sp

from tfs.dynamics import primitive_function

from . import certificates as C
from .obligations import Obligation, Verdict, lemma_obligation
from .tape import replay
from .tier0 import exact_param
from .tier1 import CERTIFICATE_FILES, certified_text

__all__ = ["scaling_obligation", "primitive_cover", "certificate_coverage", "PRIMITIVE_CERTIFICATE"]

PRIMITIVE_CERTIFICATE = "T1.primitive_all_G_tau_interval"


@functools.lru_cache(maxsize=1)
def _scaling_holds() -> tuple[bool, dict]:
    f = primitive_function()
    x, v, G, thR, th, tau, gam, eps, beta, mu = sp.symbols("x v G theta_R theta tau gamma eps beta mu", real=True)
    S, k = sp.symbols("S k", positive=True)
    base = replay(f, [x, v, G, thR, th, tau, gam, eps, beta, mu])
    scaled = replay(f, [S * x, S * k * v, S * G, S * thR, S * th, k * tau, gam, S**2 * eps, k * beta, k * mu])
    dx = sp.cancel(sp.together(scaled[0][0] - S * k * base[0][0]))
    dv = sp.cancel(sp.together(scaled[1][0] - S * k**2 * base[1][0]))
    ok = dx == 0 and dv == 0
    return ok, {"x_dot": "S k f_x" if dx == 0 else str(dx), "v_dot": "S k^2 f_v" if dv == 0 else str(dv)}


def scaling_obligation() -> Obligation:
    """'The field is invariant under the scaling transfer' (expected PROVED)."""
    return lemma_obligation(
        id="T2.scaling_transfer",
        statement=("x, v, G, theta_R, theta -> S x, S k v, S G, S theta_R, S theta with eps -> S^2 eps and tau, beta, "
                   "mu -> k tau, k beta, k mu maps eq. (1)-(2) to itself with time scaled by k"),
        assumptions=("S > 0, k > 0, every other quantity symbolic",),
        parameter_range="all parameters (symbolic)",
        method="exact: the primitive's tape replayed into sympy twice, the difference cancelled",
        holds=_scaling_holds,
    )


def primitive_cover(params, cert: dict) -> tuple[bool, str]:
    """Whether the one-primitive certificate ``cert`` (system 'primitive', every real G) covers every primitive of
    a piece with ``params`` through the scaling transfer; (covered, reason or the transfer's k)."""
    if cert.get("system") != "primitive" or cert.get("G_value") is not None:
        return False, "not a certificate for one unperturbed primitive and every G"
    want = {key: Fraction(val) for key, val in cert["params"].items()}
    gamma, beta = (Fraction(str(exact_param(v))) for v in (params.gamma, params.beta))
    if "gamma" in want and gamma != want["gamma"]:
        return False, f"gamma = {params.gamma!r}, the certificate's is {want['gamma']}"
    k = beta / want["beta"]
    lo, hi = (Fraction(t) for t in cert["tau_range"])
    out = [t for t in params.tau if not lo <= Fraction(str(exact_param(t))) / k <= hi]
    if out:
        return False, f"{len(out)} of the bank's tau / k (k = {float(k):.6g}) lie outside [{lo}, {hi}]"
    return True, f"k = beta / {want['beta']} = {float(k):.6g}, S^2 = eps / {want.get('eps', '?')}"


def certificate_coverage(pieces, tier1_certs: dict) -> list[dict]:
    """For every tier-1 certificate: how many of ``pieces`` (PieceSystem-like objects with a ``params`` view:
    a list of TFSParams) it covers, and why not the others. ``tier1_certs``: obligation id -> its Certificate
    (only a PROVED certificate covers anything)."""
    rows = []
    for oid, name in CERTIFICATE_FILES.items():
        cert = C.load(name)
        claim, _ = certified_text(cert)
        checked = tier1_certs.get(oid)
        proved = checked is not None and checked.verdict == Verdict.PROVED
        covered, reasons = 0, []
        for params in pieces:
            if not proved:
                reasons.append(f"the certificate is {checked.verdict.value if checked else 'not checked'}")
                continue
            if cert["system"] == "primitive":
                ok, why = primitive_cover(params, cert)
            else:
                ok, why = False, ("one primitive in a closed loop with w = 1; a fitted piece mixes "
                                  f"{params.n_primitives} primitives with signed weights and the loop couples them")
            covered += ok
            if not ok:
                reasons.append(why)
        rows.append({"certificate": oid, "claim": claim, "covers": covered, "of": len(pieces),
                     "case": "unperturbed (theta_R = theta)" if cert["system"] == "primitive" else cert["system"],
                     "why_not": sorted(set(reasons))[:3]})
    return rows
