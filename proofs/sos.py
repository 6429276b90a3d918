"""Search sum-of-squares Lyapunov certificates with Drake (MathematicalProgram, Clarabel), round them to an
exact certificate, and store it as JSON for :mod:`proofs.certificates`.

Drake is imported lazily: checking stored certificates never needs it. Pipeline (Peyrl & Parrilo 2008):

1. ansatz V = A(z, G) + sigma * B(z, G), sigma = 1/tau; terms above quadratic only in positions (the
   mechanical structure: a dense quartic has a necessarily singular Gram matrix);
2. SOS constraints at each tau endpoint: V - eps1|z|^2 and -(grad V . F) - eps2|z|^2, F the rescaled field
   from the CasADi graph (:func:`proofs.tier1.graph_field`); solve with Clarabel;
3. round V's coefficients to rationals; recompute both polynomials exactly; round each Gram matrix, drop basis
   monomials with Q_ii ~ 0, project exactly onto {Q : m^T Q m = p} (spread each coefficient residual evenly
   over its anti-diagonal); accept only if the exact LDL^T has every pivot > 0 (checked by the stored-file
   checker itself).

Run ``python -m proofs.sos`` to (re)generate ``proofs/certificates/*.json`` for the paper's parameters, or
``python -m proofs.sos --params FILE.json`` for others (written under the same names: keep a copy).
"""

from __future__ import annotations

import argparse
import json
import time
from fractions import Fraction
from pathlib import Path

from . import certificates as C
from .tier0 import exact_param
from .tier1 import KD_DEFAULT, KP_DEFAULT, certified_text, graph_field

__all__ = ["search_certificate", "ANSATZ", "main"]


def _mons(nv, spec):
    return [tuple(m) for m in spec]


def _ansatz_primitive():
    # variables (xb, v, G)
    A = [(i, 0, j) for i in (2, 3, 4) for j in range(0, 5 - i)]
    B = [(2, 0, j) for j in range(3)] + [(1, 1, j) for j in range(3)] + [(0, 2, j) for j in range(3)]
    return A, B


def _ansatz_4state():
    # variables (p1, v1, p2, v2, G): quadratic in the state times G^j (j <= 2); terms above quadratic only in
    # the positions p1 (the primitive's xb) and p2 (the robot's e or qb): the mechanical structure.
    quad = []
    for i in range(4):
        for j in range(i, 4):
            m = [0, 0, 0, 0]
            m[i] += 1
            m[j] += 1
            quad.append(tuple(m))
    A = [q + (g,) for q in quad for g in range(3)]
    # p1^i p2^j v2^l with i + j + l in (3, 4): the robot's error is linear, its velocity may enter (it
    # feeds the primitive only through its position); the primitive's velocity v1 stays quadratic.
    A += [(i, 0, j, d - i - j, g) for d in (3, 4) for i in range(d + 1) for j in range(d + 1 - i) for g in range(5 - d)]
    return A, []


ANSATZ = {"primitive": _ansatz_primitive, "computed_torque": _ansatz_4state, "pd_servo": _ansatz_4state}


def _to_drake_poly(p: dict, z, extra_value=None):
    """A Fraction polynomial over z (+ one trailing variable substituted by ``extra_value``) as an Expression."""
    out = 0
    for m, c in p.items():
        term = float(c) * (float(extra_value) ** m[-1] if extra_value is not None else 1.0)
        for zi, e in zip(z, m[: len(z)]):
            if e:
                term = term * zi**e
        out = out + term
    return out


def _exact_vdot(V: dict, field: list, nv: int, ns: int, tau: Fraction) -> dict:
    """-(grad V . F) at tau, exactly (the same arithmetic as the checker)."""
    Ve = C._subs_drop(V, nv, 1 / tau)
    Fe = [C._subs_drop(f, nv, tau) for f in field]
    out = {}
    for j in range(ns):
        out = C._add(out, C._mul(C._diff(Ve, j), Fe[j]))
    return {m: -c for m, c in out.items()}, Ve


def _round_gram(target: dict, basis: list, Qf, *, drop_tol=1e-9, denom=10**12):
    """Exact Gram matrix for ``target`` near the float ``Qf``: drop, round, project. None if impossible."""
    import numpy as np

    Qf = np.asarray(Qf, dtype=float)
    scale = max(1.0, float(np.max(np.abs(np.diag(Qf)))))
    keep = [i for i in range(len(basis)) if Qf[i, i] > drop_tol * scale]
    basis = [basis[i] for i in keep]
    Qf = Qf[np.ix_(keep, keep)]
    n = len(basis)
    Q = [[Fraction(round(Qf[i, j] * denom), denom) for j in range(n)] for i in range(n)]
    for i in range(n):
        for j in range(i):
            Q[i][j] = Q[j][i]
    pairs: dict = {}
    for i in range(n):
        for j in range(n):
            m = tuple(a + b for a, b in zip(basis[i], basis[j]))
            pairs.setdefault(m, []).append((i, j))
    if any(m not in pairs for m in target):
        return None
    for m, ij in pairs.items():
        r = target.get(m, Fraction(0)) - sum(Q[i][j] for i, j in ij)
        if r:
            d = r / len(ij)
            for i, j in ij:
                Q[i][j] += d
    return {"basis": [list(b) for b in basis], "Q": [[str(c) for c in row] for row in Q]}


def search_certificate(system: str, params, *, tau_range, kp=KP_DEFAULT, kd=KD_DEFAULT, eps1="1/1000000",
                       eps2="1/1000000", G_value=None, v_denom=10**9) -> dict:
    """Search, round and verify a certificate for ``system``; returns the JSON-ready dict.

    Raises :class:`proofs.certificates.CertificateError` when the search fails or the rounding does not give
    an exact certificate. ``G_value``: fix the goal (the certificate then holds for that G only).
    """
    from pydrake.all import ClarabelSolver, MathematicalProgram, Polynomial, Variables  # lazy: drake optional

    g, e, b, m_ = (exact_param(getattr(params, k)) for k in ("gamma", "eps", "beta", "mu"))
    fld = graph_field(system, g, e, b, m_, kp=kp, kd=kd, G_value=G_value)
    names, state = fld["variables"], fld["state"]
    nv, ns = len(names), len(state)
    tau_lo, tau_hi = (Fraction(str(t)) for t in tau_range)
    taus = [tau_lo] if tau_lo == tau_hi else [tau_lo, tau_hi]
    A, B = ANSATZ[system]()
    if G_value is not None:  # drop G: keep the G-free monomials only
        A = [m[:-1] for m in A if m[-1] == 0]
        B = [m[:-1] for m in B if m[-1] == 0]
    if tau_lo == tau_hi:
        B = []
    e1, e2 = Fraction(eps1), Fraction(eps2)

    prog = MathematicalProgram()
    z = prog.NewIndeterminates(nv, "z")
    zvars = Variables(z)
    a = prog.NewContinuousVariables(len(A), "a")
    bb = prog.NewContinuousVariables(len(B), "b")

    def mono(mm):
        t = 1.0
        for zi, ex in zip(z, mm):
            if ex:
                t = t * zi**ex
        return t

    z2 = sum(z[i] ** 2 for i in range(ns))
    grams = []
    t0 = time.perf_counter()
    for t in taus:
        s = 1.0 / float(t)
        V = sum(a[i] * mono(mm) for i, mm in enumerate(A)) + s * sum(bb[i] * mono(mm) for i, mm in enumerate(B))
        F = [_to_drake_poly(f, z, t) for f in fld["field"]]
        Vdot = sum(V.Differentiate(z[j]) * F[j] for j in range(ns))
        Q1, m1 = prog.AddSosConstraint(Polynomial(V - float(e1) * z2, zvars))
        Q2, m2 = prog.AddSosConstraint(Polynomial(-Vdot - float(e2) * z2, zvars))
        grams.append((Q1, m1, Q2, m2))
    # Normalise: a bounded objective keeps the certificate away from the margins.
    prog.AddLinearCost(0.0 * a[0])
    result = ClarabelSolver().Solve(prog)
    solve_s = time.perf_counter() - t0
    if not result.is_success():
        raise C.CertificateError(f"{system}: SOS program infeasible or failed ({result.get_solution_result()})")

    def exps(mb):
        return [tuple(int(mon.degree(zi)) for zi in z) for mon in mb]

    # Exact V from rounded coefficients, over variables + [sigma].
    V = {}
    for i, mm in enumerate(A):
        c = Fraction(round(result.GetSolution(a[i]) * v_denom), v_denom)
        if c:
            V[tuple(mm) + (0,)] = c
    for i, mm in enumerate(B):
        c = Fraction(round(result.GetSolution(bb[i]) * v_denom), v_denom)
        if c:
            V[tuple(mm) + (1,)] = c
    zz = {tuple(2 if i == j else 0 for i in range(nv)): Fraction(1) for j in range(ns)}
    endpoints = []
    for t, (Q1, m1, Q2, m2) in zip(taus, grams):
        mVdot, Ve = _exact_vdot(V, fld["field"], nv, ns, t)
        g1 = _round_gram(C._add(Ve, zz, -e1), exps(m1), result.GetSolution(Q1))
        g2 = _round_gram(C._add(mVdot, zz, -e2), exps(m2), result.GetSolution(Q2))
        if g1 is None or g2 is None:
            raise C.CertificateError(f"{system}: rounding failed at tau = {t} (a monomial lost its Gram entries)")
        endpoints.append({"tau": str(t), "V_gram": g1, "Vdot_gram": g2})
    cert = {
        "format": "tfs-sos-lyapunov/1",
        "system": system,
        "variables": names,
        "state": state,
        # the unperturbed primitive does not depend on mu: not recorded, so any mu is covered
        "params": {"gamma": str(g), "eps": str(e), "beta": str(b)} | ({} if system == "primitive" else {"mu": str(m_)}),
        "gains": {"Kp": str(Fraction(str(kp))), "Kd": str(Fraction(str(kd)))} if system != "primitive" else {},
        "tau_range": [str(tau_lo), str(tau_hi)],
        "G_value": None if G_value is None else str(Fraction(str(G_value))),
        "rescaling": C.poly_to_json(fld["rescaling"]),
        "field": [C.poly_to_json(f) for f in fld["field"]],
        "V": C.poly_to_json(V),
        "margins": {"eps1": str(e1), "eps2": str(e2)},
        "endpoints": endpoints,
        "search": {"solver": "Clarabel via Drake MathematicalProgram", "solve_s": round(solve_s, 4),
                   "ansatz_A": [list(m) for m in A], "ansatz_B": [list(m) for m in B]},
    }
    C.check_certificate(cert)  # raises unless exact
    return cert


def main(argv=None) -> int:
    """Regenerate the stored SOS certificates with Drake (``python -m proofs.sos``); returns the exit status."""
    from tfs.files import atomic_write
    from tfs.params import PAPER, TFSParams

    ap = argparse.ArgumentParser(prog="python -m proofs.sos", description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, help="TFSParams JSON (default: the paper's)")
    ap.add_argument("--out", type=Path, default=C.CERT_DIR)
    args = ap.parse_args(argv)
    params = TFSParams.from_dict(json.loads(args.params.read_text())) if args.params else PAPER
    jobs = [
        ("primitive", "primitive_tau_interval", (params.tau_min, params.tau_max)),
        ("computed_torque", "computed_torque_cascade", (params.tau_min, params.tau_min)),
        ("pd_servo", "pd_servo_feedback", (params.tau_min, params.tau_min)),
        ("computed_torque", "computed_torque_cascade_tau_max", (params.tau_max, params.tau_max)),
        ("pd_servo", "pd_servo_feedback_tau_max", (params.tau_max, params.tau_max)),
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    for system, name, tr in jobs:
        t0 = time.perf_counter()
        cert = search_certificate(system, params, tau_range=tr)
        claim, rng = certified_text(cert)  # generated from the content, as the checker regenerates it
        lo, hi = cert["tau_range"]
        cert = {"claim": claim, "range": rng, "tau_must_cover_params": Fraction(lo) != Fraction(hi), **cert}
        atomic_write(args.out / f"{name}.json", json.dumps(cert, indent=1))
        print(f"{name}: ok in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
