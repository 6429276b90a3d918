"""The TFS vector field, eqs. (1)-(4) of Ijspeert, Nakanishi & Schaal (2001), written once in CasADi.

Per primitive i of one degree of freedom (displacement coordinates of a movement segment: x_i starts at 0,
the goal displacement is G):

    v_i' = tau_i * (gamma + x_i**2 / (G**2 + eps)) * (-v_i + beta*(G - x_i) + mu*(theta_R - theta) + C)   (1)
    x_i' = v_i                                                                                              (2)
    theta  = sum_i w_i x_i                                                                                  (3)
    theta' = sum_i w_i v_i                                                                                  (4)

C [rad/s] is an additive coupling term (obstacle repulsion, :mod:`tfs.coupling`), 0 in the paper. It enters
beside the feedback, so for mu > 0 it is exactly the feedback of a shifted realised angle,
``mu*(theta_R - theta) + C = mu*((theta_R + C/mu) - theta)`` (:func:`coupling_as_feedback`): the compiled
stepper, which has a theta_R input, runs a coupled system unchanged. :func:`coupled_dof_function` is the graph
with C as an input, the reference that equivalence is tested against.

:func:`primitive_rhs` is the only place these equations are typed. Everything else (numeric evaluation,
Jacobians, the stepper, the reference integrator, the proofs, the plots) is derived from the CasADi graphs
built here. The Lyapunov function of eq. (5) lives here too, so that the proofs and the tests share it.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from .params import TFSParams

__all__ = [
    "primitive_rhs",
    "gain",
    "primitive_function",
    "dof_function",
    "vector_field",
    "lyapunov_V",
    "lyapunov_function",
    "robot_function",
    "coupled_dof_function",
    "coupling_as_feedback",
]


def gain(x, G, gamma, eps):
    """The state-dependent gain ``gamma + x**2 / (G**2 + eps)`` of eq. (1) (symbolic or numeric)."""
    return gamma + x**2 / (G**2 + eps)


def primitive_rhs(x, v, G, theta_R, theta, tau, gamma, eps, beta, mu, coupling=None):
    """Right-hand side (x', v') of eqs. (1)-(2), elementwise over primitives.

    Parameters are CasADi expressions (SX or MX) or numbers: x [rad], v [rad/s], goal displacement G [rad],
    realised joint angle theta_R and planned angle theta [rad] (same coordinates), tau [1/s], gamma [-],
    eps [rad^2], beta [1/s], mu [1/s], and the coupling term C [rad/s] (None: the paper's system, no term
    added). Returns ``(x_dot, v_dot)``.
    """
    drive = -v + beta * (G - x) + mu * (theta_R - theta)
    if coupling is not None:
        drive = drive + coupling
    v_dot = tau * gain(x, G, gamma, eps) * drive
    x_dot = v
    return x_dot, v_dot


@functools.lru_cache(maxsize=None)
def primitive_function() -> ca.Function:
    """One primitive with every quantity symbolic: the graph the proofs read.

    ``tfs_primitive(x, v, G, theta_R, theta, tau, gamma, eps, beta, mu) -> (x_dot, v_dot)``, all scalars (SX).
    """
    names = ["x", "v", "G", "theta_R", "theta", "tau", "gamma", "eps", "beta", "mu"]
    syms = [ca.SX.sym(n) for n in names]
    x_dot, v_dot = primitive_rhs(*syms)
    return ca.Function("tfs_primitive", syms, [x_dot, v_dot], names, ["x_dot", "v_dot"])


@functools.lru_cache(maxsize=None)
def dof_function(n_primitives: int, *, feedback: bool = True) -> ca.Function:
    """The mixture of one DOF, eqs. (1)-(4), with every parameter symbolic.

    ``tfs_dof(x[N], v[N], w[N], G, theta_R, tau[N], gamma, eps, beta, mu) -> (x_dot[N], v_dot[N], theta, theta_dot)``.

    With ``feedback=False`` the realised angle is the plan itself (theta_R = theta: no perturbation) and the
    theta_R input is ignored; the graph is the same equation with theta_R substituted.
    """
    n = int(n_primitives)
    x, v, w, tau = (ca.SX.sym(s, n) for s in ("x", "v", "w", "tau"))
    G, theta_R, gamma, eps, beta, mu = (ca.SX.sym(s) for s in ("G", "theta_R", "gamma", "eps", "beta", "mu"))
    theta = ca.dot(w, x)  # eq. (3)
    theta_dot = ca.dot(w, v)  # eq. (4)
    x_dot, v_dot = primitive_rhs(x, v, G, theta_R if feedback else theta, theta, tau, gamma, eps, beta, mu)
    return ca.Function(
        "tfs_dof" if feedback else "tfs_dof_free",
        [x, v, w, G, theta_R, tau, gamma, eps, beta, mu],
        [x_dot, v_dot, theta, theta_dot],
        ["x", "v", "w", "G", "theta_R", "tau", "gamma", "eps", "beta", "mu"],
        ["x_dot", "v_dot", "theta", "theta_dot"],
    )


@functools.lru_cache(maxsize=None)
def coupled_dof_function(n_primitives: int) -> ca.Function:
    """The mixture of one DOF with the coupling term C as an input, eqs. (1)-(4).

    Parameters
    ----------
    n_primitives : int
        N.

    Returns
    -------
    casadi.Function
        ``tfs_dof_coupled(x[N], v[N], w[N], G, theta_R, C, tau[N], gamma, eps, beta, mu) -> (x_dot[N], v_dot[N],
        theta, theta_dot)``: :func:`dof_function` with C [rad/s] added beside ``mu*(theta_R - theta)``.
    """
    n = int(n_primitives)
    x, v, w, tau = (ca.SX.sym(s, n) for s in ("x", "v", "w", "tau"))
    G, theta_R, C, gamma, eps, beta, mu = (ca.SX.sym(s) for s in ("G", "theta_R", "C", "gamma", "eps", "beta", "mu"))
    theta = ca.dot(w, x)
    theta_dot = ca.dot(w, v)
    x_dot, v_dot = primitive_rhs(x, v, G, theta_R, theta, tau, gamma, eps, beta, mu, coupling=C)
    return ca.Function(
        "tfs_dof_coupled", [x, v, w, G, theta_R, C, tau, gamma, eps, beta, mu], [x_dot, v_dot, theta, theta_dot],
        ["x", "v", "w", "G", "theta_R", "C", "tau", "gamma", "eps", "beta", "mu"],
        ["x_dot", "v_dot", "theta", "theta_dot"],
    )


def coupling_as_feedback(theta_R, coupling, mu):
    """The realised angle that makes the feedback input carry the coupling term: ``theta_R + C / mu``.

    ``mu*((theta_R + C/mu) - theta) = mu*(theta_R - theta) + C`` exactly (module docstring), so stepping
    :func:`dof_function` with this angle steps :func:`coupled_dof_function` with C.

    Parameters
    ----------
    theta_R : array_like, shape (D,)
        Realised angles [rad] (any coordinates: only differences to theta enter eq. 1).
    coupling : array_like, shape (D,)
        C [rad/s].
    mu : array_like, shape (D,) or float
        The feedback gain of each DOF's active piece [1/s]; must be > 0 where C is not 0.

    Returns
    -------
    ndarray, shape (D,)
        The shifted realised angles [rad].

    Raises
    ------
    ValueError
        When C is not finite, or not 0 on a DOF whose mu is 0 (the feedback input cannot carry it).
    """
    tr = np.asarray(theta_R, dtype=float)
    c = np.asarray(coupling, dtype=float)
    if c.shape not in ((), tr.shape):
        raise ValueError(f"the coupling term must have one value per DOF, shape {tr.shape}, got shape {c.shape}")
    c = np.broadcast_to(c, tr.shape)
    m = np.broadcast_to(np.asarray(mu, dtype=float), tr.shape)
    if not np.all(np.isfinite(c)):
        raise ValueError(f"the coupling term must be finite [rad/s], got {coupling!r}")
    if np.any((c != 0) & ~(m > 0)):
        raise ValueError("a coupling term needs mu > 0 on its DOF (it enters eq. 1 through the feedback)")
    return tr + np.divide(c, m, out=np.zeros(tr.shape), where=c != 0)


def vector_field(params: TFSParams, n_dofs: int = 1, *, feedback: bool = True) -> ca.Function:
    """The full TFS of ``n_dofs`` DOFs with the numeric parameters of ``params``.

    ``tfs_rhs(x[D*N], v[D*N], G[D], theta_R[D], w[D*N]) -> (x_dot[D*N], v_dot[D*N])``; primitive i of DOF d is
    entry ``d*N + i``. All angles are displacements from the segment's start posture [rad].
    """
    if n_dofs < 1:
        raise ValueError(f"vector_field: n_dofs must be >= 1, got {n_dofs}")
    n = params.n_primitives
    f = dof_function(n, feedback=feedback)
    x, v, w = (ca.SX.sym(s, n_dofs * n) for s in ("x", "v", "w"))
    G, theta_R = ca.SX.sym("G", n_dofs), ca.SX.sym("theta_R", n_dofs)
    tau = ca.DM(params.tau)
    xd, vd = [], []
    for d in range(n_dofs):
        s = slice(d * n, (d + 1) * n)
        out = f(x[s], v[s], w[s], G[d], theta_R[d], tau, params.gamma, params.eps, params.beta, params.mu)
        xd.append(out[0])
        vd.append(out[1])
    return ca.Function(
        "tfs_rhs", [x, v, G, theta_R, w], [ca.vertcat(*xd), ca.vertcat(*vd)],
        ["x", "v", "G", "theta_R", "w"], ["x_dot", "v_dot"],
    )


def lyapunov_V(x, v, G, tau, gamma, eps, beta):
    """The paper's Lyapunov function, eq. (5), for one primitive with theta_R = theta.

    With xb = x - G:
    ``V = v**2/2 + beta*tau/(12*(G**2+eps)) * (3 xb**2 + 8 G xb + 6 gamma eps + 6 G**2 (gamma+1)) * xb**2``.
    Along the flow V' = -tau * gain(x) * v**2 (the paper's eq. (6) prints v'**2, a typo).
    """
    xb = x - G
    bracket = 3 * xb**2 + 8 * G * xb + 6 * gamma * eps + 6 * G**2 * (gamma + 1)
    return 0.5 * v**2 + beta * tau / (12 * (G**2 + eps)) * bracket * xb**2


@functools.lru_cache(maxsize=None)
def lyapunov_function() -> ca.Function:
    """``tfs_lyapunov(x, v, G, tau, gamma, eps, beta) -> V`` (eq. 5), scalars, SX."""
    names = ["x", "v", "G", "tau", "gamma", "eps", "beta"]
    syms = [ca.SX.sym(n) for n in names]
    return ca.Function("tfs_lyapunov", syms, [lyapunov_V(*syms)], names, ["V"])


@functools.lru_cache(maxsize=None)
def robot_function(kind: str) -> ca.Function:
    """The robot side of a closed loop as an SX Function ``(p, pd, theta, Kp, Kd) -> pdd``.

    Parameters
    ----------
    kind : {"computed_torque", "pd_servo"}
        ``"computed_torque"``: p is the tracking error e of the computed-torque loop,
        :math:`\\ddot e = -K_d \\dot e - K_p e`; ``"pd_servo"``: p is the joint angle q of a PD-servoed joint
        that follows the plan, :math:`\\ddot q = K_p (\\theta - q) - K_d \\dot q`.

    Returns
    -------
    casadi.Function
        ``robot_{kind}`` with inputs ``p, pd, theta, Kp, Kd`` and output ``pdd``; the fit's stability screening
        (:mod:`tfs.stability`) and the proofs use this one graph.
    """
    p, pd, theta, kp, kd = (ca.SX.sym(n) for n in ("p", "pd", "theta", "Kp", "Kd"))
    if kind == "computed_torque":  # p = e: tracking error of the computed-torque loop
        pdd = -kd * pd - kp * p
    elif kind == "pd_servo":  # p = q: joint angle under a PD servo towards theta
        pdd = kp * (theta - p) - kd * pd
    else:
        raise ValueError(f"unknown robot kind {kind!r}")
    return ca.Function(f"robot_{kind}", [p, pd, theta, kp, kd], [pdd], ["p", "pd", "theta", "Kp", "Kd"], ["pdd"])
