"""Exact checker of stored sum-of-squares Lyapunov certificates, using only :mod:`fractions`.

It runs without Drake, CasADi or sympy. A certificate (JSON, see ``proofs/certificates/*.json``) holds

* ``variables``: names of the polynomial variables, state first (``state``), then free parameters (e.g. G);
* ``field``: the time-rescaled vector field ``F = r * f`` (one polynomial per state, over ``variables + [tau]``)
  and ``rescaling`` ``r`` (a polynomial in the free parameters, required > 0: it changes time, not signs);
* ``V``: the Lyapunov function, a polynomial over ``variables + [sigma]`` with ``sigma = 1/tau``;
* ``tau_range`` ``[tau_lo, tau_hi]`` and, for each endpoint, Gram matrices ``Q`` over monomial bases ``m`` for
  ``V - eps1 |z|^2 = m^T Q m`` and ``-(grad V . F) - eps2 |z|^2 = m^T Q m``.

The checker recomputes ``V' = grad V . F`` itself, so a tampered V, field or Gram matrix fails. It verifies that
V and V' are affine in sigma after ``sigma*tau = 1`` (so SOS at both endpoints covers every tau in between:
a convex combination of two SOS polynomials is SOS), that each identity holds coefficient by coefficient in
exact rationals, and that each Gram matrix is positive definite by an exact LDL^T (every pivot > 0).
Proven then, for all tau in the range and all values of the free parameters: V >= eps1|z|^2 and
dV/dt = (grad V . F)/r <= -eps2 |z|^2 / r < 0 away from z = 0: global asymptotic stability of z = 0.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

__all__ = ["CertificateError", "Poly", "check_certificate", "load", "CERT_DIR", "poly_from_json", "poly_to_json"]

CERT_DIR = Path(__file__).resolve().parent / "certificates"

Poly = dict  # {exponent tuple: Fraction}


class CertificateError(ValueError):
    """A stored certificate does not verify; the message says which step failed."""


# ------------------------------------------------------------------------------------------- polynomials
def poly_from_json(terms, nvars: int) -> Poly:
    """A polynomial from its JSON form ``[[exponents, "p/q"], ...]`` (exact coefficients, like terms summed).

    Parameters
    ----------
    terms : list
        Pairs of an exponent list and a rational written as a string.
    nvars : int
        Number of variables every exponent list must have.

    Returns
    -------
    dict
        Exponent tuple -> nonzero :class:`fractions.Fraction`.
    """
    out: Poly = {}
    for exps, c in terms:
        exps = tuple(int(e) for e in exps)
        if len(exps) != nvars or any(e < 0 for e in exps):
            raise CertificateError(f"monomial {exps} does not have {nvars} nonnegative exponents")
        c = Fraction(c)
        if c:
            out[exps] = out.get(exps, Fraction(0)) + c
    return {m: c for m, c in out.items() if c}


def poly_to_json(p: Poly) -> list:
    """The JSON form of a polynomial, monomials sorted (the inverse of :func:`poly_from_json`)."""
    return [[list(m), str(c)] for m, c in sorted(p.items())]


def _add(p: Poly, q: Poly, s: Fraction = Fraction(1)) -> Poly:
    out = dict(p)
    for m, c in q.items():
        out[m] = out.get(m, Fraction(0)) + s * c
    return {m: c for m, c in out.items() if c}


def _mul(p: Poly, q: Poly) -> Poly:
    out: Poly = {}
    for m1, c1 in p.items():
        for m2, c2 in q.items():
            m = tuple(a + b for a, b in zip(m1, m2))
            out[m] = out.get(m, Fraction(0)) + c1 * c2
    return {m: c for m, c in out.items() if c}


def _diff(p: Poly, i: int) -> Poly:
    out: Poly = {}
    for m, c in p.items():
        if m[i]:
            mm = list(m)
            mm[i] -= 1
            out[tuple(mm)] = out.get(tuple(mm), Fraction(0)) + c * m[i]
    return {m: c for m, c in out.items() if c}


def _subs_drop(p: Poly, i: int, value: Fraction) -> Poly:
    """Substitute variable i := value and drop that coordinate."""
    out: Poly = {}
    for m, c in p.items():
        mm = m[:i] + m[i + 1:]
        out[mm] = out.get(mm, Fraction(0)) + c * value ** m[i]
    return {m: c for m, c in out.items() if c}


def _extend(p: Poly, n_extra: int) -> Poly:
    return {m + (0,) * n_extra: c for m, c in p.items()}


# ------------------------------------------------------------------------------------------- Gram checks
def _gram_poly(basis: list[tuple], Q: list[list[Fraction]]) -> Poly:
    out: Poly = {}
    n = len(basis)
    for i in range(n):
        for j in range(n):
            if Q[i][j]:
                m = tuple(a + b for a, b in zip(basis[i], basis[j]))
                out[m] = out.get(m, Fraction(0)) + Q[i][j]
    return {m: c for m, c in out.items() if c}


def ldl_pivots(Q: list[list[Fraction]]) -> list[Fraction]:
    """Exact LDL^T pivots of a symmetric matrix; raises CertificateError unless every pivot is > 0."""
    n = len(Q)
    A = [row[:] for row in Q]
    for i in range(n):
        for j in range(n):
            if A[i][j] != A[j][i]:
                raise CertificateError(f"Gram matrix not symmetric at ({i}, {j})")
    pivots = []
    for kk in range(n):
        d = A[kk][kk]
        if d <= 0:
            raise CertificateError(f"Gram matrix not positive definite: pivot {kk} is {d}")
        pivots.append(d)
        for i in range(kk + 1, n):
            if A[i][kk]:
                f = A[i][kk] / d
                for j in range(kk + 1, n):
                    if A[kk][j]:
                        A[i][j] -= f * A[kk][j]
    return pivots


def _check_gram(name: str, target: Poly, gram: dict, nvars: int) -> dict:
    basis = [tuple(int(e) for e in m) for m in gram["basis"]]
    if any(len(m) != nvars for m in basis):
        raise CertificateError(f"{name}: basis monomials must have {nvars} exponents")
    Q = [[Fraction(c) for c in row] for row in gram["Q"]]
    if len(Q) != len(basis) or any(len(r) != len(basis) for r in Q):
        raise CertificateError(f"{name}: Gram matrix shape does not match the basis ({len(basis)})")
    diff = _add(_gram_poly(basis, Q), target, Fraction(-1))
    if diff:
        m, c = next(iter(sorted(diff.items())))
        raise CertificateError(f"{name}: m^T Q m differs from the polynomial at {len(diff)} monomials, e.g. {m}: {c}")
    pivots = ldl_pivots(Q)
    return {"basis_size": len(basis), "min_pivot": float(min(pivots)), "exact_identity": True}


# ------------------------------------------------------------------------------------------- the check
def load(name_or_path) -> dict:
    """A stored certificate: a bare name is looked up in ``proofs/certificates/``, anything else is a path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"tier1_..."`` (no suffix) or a JSON file.

    Returns
    -------
    dict
        The certificate as stored, not yet checked (:func:`check_certificate` checks it).
    """
    p = Path(name_or_path)
    if not p.suffix:
        p = CERT_DIR / f"{name_or_path}.json"
    with open(p) as fh:
        return json.load(fh)


def check_certificate(cert: dict, *, field: list[Poly] | None = None) -> dict:
    """Verify ``cert`` exactly. Returns evidence on success, raises :class:`CertificateError` otherwise.

    ``field``: the rescaled field recomputed from the CasADi graph (over ``variables + [tau]``); when given it
    must equal the stored field exactly, and is the one used. Without it the stored field is used (a test
    checks the stored fields against the graph).
    """
    names = list(cert["variables"])
    state = list(cert["state"])
    if names[: len(state)] != state:
        raise CertificateError("state variables must come first in 'variables'")
    nv, ns = len(names), len(state)
    stored = [poly_from_json(t, nv + 1) for t in cert["field"]]
    if len(stored) != ns:
        raise CertificateError(f"field has {len(stored)} components for {ns} states")
    if field is not None:
        field = [{tuple(m): Fraction(c) for m, c in f.items() if c} for f in field]
        if field != stored:
            raise CertificateError("the stored field differs from the CasADi graph's field")
    F = stored
    r = poly_from_json(cert["rescaling"], nv)
    if any(m[i] for m in r for i in range(ns)):
        raise CertificateError("the rescaling must not depend on the state")
    # r > 0: positive constant plus monomials with positive coefficients and even exponents.
    if not (r.get((0,) * nv, 0) > 0 and all(c > 0 and all(e % 2 == 0 for e in m) for m, c in r.items())):
        raise CertificateError("the rescaling is not shown positive (positive even monomials, constant > 0)")
    V = poly_from_json(cert["V"], nv + 1)  # last variable: sigma
    if any(m[-1] > 1 for m in V):
        raise CertificateError("V must be affine in sigma")
    if any(not any(m[:ns]) for m in V):
        raise CertificateError("V must vanish at z = 0 (a monomial is free of the state)")
    eps1, eps2 = Fraction(cert["margins"]["eps1"]), Fraction(cert["margins"]["eps2"])
    if eps1 <= 0 or eps2 <= 0:
        raise CertificateError("margins eps1, eps2 must be > 0")
    tau_lo, tau_hi = (Fraction(t) for t in cert["tau_range"])
    if not 0 < tau_lo <= tau_hi:
        raise CertificateError("need 0 < tau_lo <= tau_hi")

    # V' over variables + [sigma, tau]; then sigma*tau = 1 must leave it affine in sigma with no tau left.
    Vx = _extend(V, 1)
    Fx = [{m[:nv] + (0,) + m[nv:]: c for m, c in f.items()} for f in F]
    Vdot: Poly = {}
    for j in range(ns):
        Vdot = _add(Vdot, _mul(_diff(Vx, j), Fx[j]))
    reduced: Poly = {}
    for m, c in Vdot.items():
        net = m[nv] - m[nv + 1]  # power of sigma after sigma*tau = 1
        key = m[:nv] + (net,)
        reduced[key] = reduced.get(key, Fraction(0)) + c
    reduced = {m: c for m, c in reduced.items() if c}
    if tau_lo != tau_hi and any(m[-1] not in (0, 1) for m in reduced):
        raise CertificateError("V' is not affine in sigma = 1/tau: the endpoint argument does not apply")

    z2 = {tuple(2 if i == j else 0 for i in range(nv)): Fraction(1) for j in range(ns)}
    evidence = {"endpoints": []}
    endpoints = cert["endpoints"]
    wanted = [tau_lo] if tau_lo == tau_hi else [tau_lo, tau_hi]
    if sorted(Fraction(e["tau"]) for e in endpoints) != wanted:
        raise CertificateError(f"endpoints {[e['tau'] for e in endpoints]} do not match tau_range {cert['tau_range']}")
    for ep in endpoints:
        t = Fraction(ep["tau"])
        sigma = 1 / t
        Ve = _subs_drop(V, nv, sigma)
        Vde = {}
        for m, c in reduced.items():
            mm = m[:nv]
            Vde[mm] = Vde.get(mm, Fraction(0)) + c * (sigma ** m[-1] if m[-1] >= 0 else t ** (-m[-1]))
        Vde = {m: c for m, c in Vde.items() if c}
        e1 = _check_gram(f"V at tau={t}", _add(Ve, z2, -eps1), ep["V_gram"], nv)
        e2 = _check_gram(f"-V' at tau={t}", _add({m: -c for m, c in Vde.items()}, z2, -eps2), ep["Vdot_gram"], nv)
        evidence["endpoints"].append({"tau": str(t), "V": e1, "minus_V_dot": e2})
    evidence["covers"] = f"all tau in [{tau_lo}, {tau_hi}] and all real {names[ns:] or 'no free parameters'}"
    return evidence
