"""Tier 2: the signed-weight counterexample, float screening of weight vectors, and :func:`verify_model`, the exact
per-piece verdicts of a fitted model (:mod:`proofs.pieces`; the float functions below are not used for it).

With the mu-coupling active (theta_R from the robot, not theta itself) the primitives of one DOF no longer
decouple, and stability depends on the weight vector: positive weights are fine, signed weights (which a
least-squares fit produces) can destabilise the mixture. So each fitted weight vector is checked, here by the
eigenvalues of the Jacobian of the CasADi graph (:func:`tfs.stability.mixture_jacobians`, the fit's screening
:func:`tfs.stability.weights_locally_stable`) at the equilibrium:

* robot blocked (theta_R held, by default at the segment's start, 0 in displacement coordinates), state (x, v);
* robot under a PD servo, q'' = Kp (theta - q) - Kd q', theta_R = q; state (x, v, q, q').

These are local (linearised) results in floating point: ``NUMERICALLY_SUPPORTED`` when stable, ``REFUTED``
when an eigenvalue has a positive real part (Lyapunov's indirect method: the equilibrium is unstable). The API
takes arrays only, so it does not depend on the movement-model class.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import sympy as sp

from tfs.params import PAPER, TFSParams
from tfs.stability.jacobians import RE_TOL, jacobian_functions, mixture_jacobians, weights_locally_stable

from .obligations import Certificate, Obligation, Verdict, tool_versions
from .tape import replay
from .tier0 import exact_param
from .tier1 import KD_DEFAULT, KP_DEFAULT

__all__ = ["verify_model", "weights_locally_stable", "verify_model_weights", "mixture_jacobians", "signed_weight_obligation", "SUM_W_RTOL",
           "COUNTEREXAMPLE"]

SUM_W_RTOL = 1e-9  # sum w = 1 "to round-off": relative to sum |w| (a fit's KKT solution meets it to ~1e-12)

COUNTEREXAMPLE = {"w": (5.0, -4.0), "tau": (15.0, 150.0), "G": 1.0}


def _rate_report(J):
    lam = np.linalg.eigvals(J)
    i = int(np.argmax(lam.real))
    return float(lam[i].real), complex(lam[i])


def verify_model_weights(weights, goals, params: TFSParams = PAPER, *, kp=KP_DEFAULT, kd=KD_DEFAULT,
                         tau=None) -> list[Certificate]:
    """Check every (segment, DOF) weight vector of a fitted model.

    Parameters
    ----------
    weights : array_like, shape (n_segments, n_dofs, N)
        Mixture weights w [-]
    goals : array_like, shape (n_segments, n_dofs)
        Goal displacements G [rad]
    params : TFSParams
        N must match ``weights.shape[2]``
    kp, kd : float
        PD servo gains [1/s^2], [1/s] of the joint q'' = kp (theta - q) - kd q'
    tau : array_like, shape (N,), optional
        Time constants [1/s] (default ``params.tau``)

    Returns
    -------
    list of Certificate, one per (segment, DOF) with id ``T2.weights[s,d]``: ``NUMERICALLY_SUPPORTED`` if the
    blocked-robot and servo linearisations are stable and sum w = 1 to round-off; ``REFUTED`` with the
    eigenvalue as witness if either is unstable (or sum w != 1); evidence holds the slowest terminal rate
    (-max Re lambda of the unperturbed, blocked and servo linearisations [1/s]).
    """
    W = np.asarray(weights, dtype=float)
    Gs = np.asarray(goals, dtype=float)
    if W.ndim != 3:
        raise ValueError(f"verify_model_weights: weights must have shape (n_segments, n_dofs, N), got {W.shape}")
    if Gs.shape != W.shape[:2]:
        raise ValueError(f"verify_model_weights: goals must have shape {W.shape[:2]}, got {Gs.shape}")
    if W.shape[2] != params.n_primitives and tau is None:
        raise ValueError(f"verify_model_weights: weights have N = {W.shape[2]} but params.n_primitives = "
                         f"{params.n_primitives}; pass matching params or tau")
    if not (np.all(np.isfinite(W)) and np.all(np.isfinite(Gs))):
        raise ValueError("verify_model_weights: weights and goals must be finite")
    tau = params.tau if tau is None else np.asarray(tau, dtype=float)
    out = []
    versions = tool_versions()
    for s in range(W.shape[0]):
        for d in range(W.shape[1]):
            t0 = time.perf_counter()
            w, G = W[s, d], float(Gs[s, d])
            sw = float(np.sum(w))
            sum_ok = abs(sw - 1.0) <= SUM_W_RTOL * max(1.0, float(np.sum(np.abs(w))))
            jb, js = mixture_jacobians(w, tau, G, params, kp=kp, kd=kd)
            # Unperturbed (theta_R = theta): decoupled, rate per primitive from its 2x2 block at x = G.
            a_G = params.gamma + G**2 / (G**2 + params.eps)
            free_rates = [np.max(np.linalg.eigvals(np.array([[0, 1], [-t * a_G * params.beta, -t * a_G]])).real)
                          for t in tau]
            re_b, lam_b = _rate_report(jb)
            re_s, lam_s = _rate_report(js)
            scale_b = max(1.0, float(np.max(np.abs(np.linalg.eigvals(jb)))))
            scale_s = max(1.0, float(np.max(np.abs(np.linalg.eigvals(js)))))
            unstable_b = re_b > RE_TOL * scale_b
            unstable_s = re_s > RE_TOL * scale_s
            evidence = {
                "sum_w": sw, "sum_w_ok": bool(sum_ok), "G": G,
                "blocked_max_re_lambda": re_b, "servo_max_re_lambda": re_s,
                "slowest_terminal_rate_per_s": {"unperturbed": -float(max(free_rates)), "blocked": -re_b,
                                                "servo": -re_s},
                "note": "|G| << sqrt(eps) makes the terminal rate slow (gain -> gamma)" if abs(G) < 0.1 * np.sqrt(params.eps) else "",
                "Kp": kp, "Kd": kd,
            }
            if unstable_b or unstable_s or not sum_ok:
                verdict = Verdict.REFUTED
                witness = {"segment": s, "dof": d, "w": w.tolist(), "G": G,
                           "blocked_eigenvalue": [lam_b.real, lam_b.imag], "servo_eigenvalue": [lam_s.real, lam_s.imag],
                           "flag": ("blocked-robot equilibrium unstable; " if unstable_b else "")
                           + ("servo loop unstable; " if unstable_s else "") + ("" if sum_ok else "sum w != 1")}
            else:
                verdict, witness = Verdict.NUMERICALLY_SUPPORTED, None
            out.append(Certificate(
                obligation_id=f"T2.weights[{s},{d}]", verdict=verdict,
                method="float eigenvalues of casadi.jacobian of the dof graph at the equilibrium (local)",
                evidence=evidence, witness=witness,
                assumptions=("theta_R held at 0 (blocked) or from a PD servo", "linearisation: local only"),
                tool_versions=versions, wall_time_s=time.perf_counter() - t0, expected=Verdict.NUMERICALLY_SUPPORTED,
                statement="the mixture with this weight vector is locally asymptotically stable (blocked, servo)",
            ))
    return out


def _hurwitz(coeffs) -> bool:
    """Exact Routh-Hurwitz test for a monic real polynomial (descending coefficients): all roots Re < 0."""
    a = [sp.Rational(c) for c in coeffs]
    n = len(a) - 1
    if any(c <= 0 for c in a):
        return False
    H = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            k_ = 2 * (j + 1) - (i + 1)
            if 0 <= k_ <= n:
                H[i, j] = a[k_]
    return all(H[:r, :r].det() > 0 for r in range(1, n + 1))


def _decide_counterexample(params: TFSParams, kp, kd):
    w, taus, G = COUNTEREXAMPLE["w"], COUNTEREXAMPLE["tau"], COUNTEREXAMPLE["G"]
    jb, js = mixture_jacobians(w, taus, G, params, kp=kp, kd=kd)
    re_b, lam_b = _rate_report(jb)
    re_s, lam_s = _rate_report(js)
    # Exact: the Jacobian graph replayed with rational inputs, its characteristic polynomial, Routh-Hurwitz.
    Jb, _ = jacobian_functions(2)
    r = [exact_param(c) for c in (params.gamma, params.eps, params.beta, params.mu)]
    wq = [exact_param(c) for c in w]
    tq = [exact_param(c) for c in taus]
    Gq = exact_param(G)
    c = r[2] * Gq / (r[2] + r[3] * sum(wq))  # theta_R held at 0 (the start)
    (Jq,) = replay(Jb, [[c, c], [0, 0], 0, wq, Gq, tq, *r])
    spat = Jb.sparsity_out(0)
    J = sp.zeros(4, 4)
    for val, i, j in zip(Jq, spat.row(), spat.get_col()):  # nonzeros of the sparse Jacobian
        J[i, j] = val
    cp = J.charpoly().all_coeffs()
    hurwitz = _hurwitz(cp)
    evidence = {"blocked_max_re_lambda": re_b, "servo_max_re_lambda": re_s,
                "charpoly_exact": [str(x_) for x_ in cp], "hurwitz_exact": hurwitz}
    witness = {"N": 2, "w": list(w), "tau": list(taus), "G": G, "theta_R": "held at 0 (start posture)",
               "blocked_eigenvalue": [lam_b.real, lam_b.imag], "servo_eigenvalue": [lam_s.real, lam_s.imag]}
    if not hurwitz and re_b > 0:
        return Verdict.REFUTED, evidence, witness
    return Verdict.OPEN, evidence, None


def signed_weight_obligation(params: TFSParams = PAPER, *, kp=KP_DEFAULT, kd=KD_DEFAULT) -> Obligation:
    """'The mu-coupled mixture is stable for any weights with sum w = 1' — expected REFUTED."""
    return Obligation.make(
        id="T2.signed_weights_mixture_stable",
        statement="the mixture with the mu-coupling active (theta_R held) is stable for any weights with sum w = 1",
        assumptions=("theta_R held at 0, the start posture (robot blocked)", "sum w = 1"),
        parameter_range=f"gamma, eps, beta, mu of the set; N = 2, w = (5, -4), tau = (15, 150), G = 1; servo Kp = {kp}, Kd = {kd}",
        method="exact Routh-Hurwitz on the replayed Jacobian graph (rational); float eigenvalues as evidence",
        decide=functools.partial(_decide_counterexample, params, kp, kd),
        expected=Verdict.REFUTED,
    )


def verify_model(model, *, gains=None, tier1=None) -> list[Certificate]:
    """Exact verdicts for every piece of a fitted :class:`tfs.model.MovementModel` (:mod:`proofs.pieces`: blocked
    at every hold, PD servo, computed torque, with the gains ``gains``, default :data:`tfs.params.SERVO_GAINS`),
    and per piece its unperturbed case covered or not by the tier-1 primitive certificate through the checked
    scaling transfer (:mod:`proofs.coverage`). ``tier1``: the tier-1 certificates already checked (id -> cert);
    default: check them here. Ids ``piece[segment k, DOF, j].case``."""
    from tfs.params import SERVO_GAINS

    from .coverage import PRIMITIVE_CERTIFICATE, primitive_cover, scaling_obligation
    from .pieces import model_piece_systems, piece_certificates, structure_obligation
    from .tier1 import CERTIFICATE_FILES, tier1_obligations
    from . import certificates as C

    gains = SERVO_GAINS if gains is None else gains
    if tier1 is None:
        tier1 = {c.obligation_id: c for c in (ob.check() for ob in tier1_obligations(model.params))}
    from .step import stability_function_obligation

    scaling = scaling_obligation().check()
    out = [structure_obligation(model.params.n_primitives).check(), scaling, stability_function_obligation().check()]
    primitive = tier1.get(PRIMITIVE_CERTIFICATE)
    cert_file = C.load(CERTIFICATE_FILES[PRIMITIVE_CERTIFICATE])
    params_of = {}
    for k, seg in enumerate(model.segments):
        for d, name in enumerate(model.joint_names):
            for j, piece in enumerate(seg.pieces[d]):
                params_of[(k, name, j)] = piece.params
    versions = tool_versions()
    systems = []
    for k, name, j, system in model_piece_systems(model):
        where = f"piece[segment {k}, {name}, {j}]"
        systems.append((where, system))
        out += piece_certificates(system, where, gains=gains)
        t0 = time.perf_counter()
        if primitive is None or primitive.verdict != Verdict.PROVED or scaling.verdict != Verdict.PROVED:
            verdict, why = Verdict.OPEN, f"{PRIMITIVE_CERTIFICATE} or the scaling transfer is not PROVED"
        else:
            ok, why = primitive_cover(params_of[(k, name, j)], cert_file)
            verdict = Verdict.PROVED if ok else Verdict.OPEN
        out.append(Certificate(
            obligation_id=f"{where}.unperturbed", verdict=verdict,
            method=f"{PRIMITIVE_CERTIFICATE} transferred by T2.scaling_transfer",
            evidence={"certificate": PRIMITIVE_CERTIFICATE, "transfer": why}, witness=None,
            assumptions=("theta_R = theta: the primitives decouple",), tool_versions=versions,
            wall_time_s=time.perf_counter() - t0, expected=Verdict.PROVED,
            statement="every primitive of the piece, unperturbed, is globally asymptotically stable at its goal"))
    from .cascade import cascade_certificate

    out.append(cascade_certificate(systems, gains=gains))
    return out
