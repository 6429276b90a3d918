"""Float linearisations of one DOF's mu-coupled mixture, from the CasADi graph, and the fit's float screening.

With the mu-coupling active (theta_R from the robot, not theta itself) the primitives of one DOF no longer
decouple, and stability depends on the weight vector: positive weights are fine, signed weights (which a
least-squares fit produces) can destabilise the mixture. The Jacobian of the graph of
:func:`tfs.dynamics.dof_function` (``casadi.jacobian``) is evaluated at the equilibrium of two closed loops:

* robot blocked (theta_R held, by default at the piece's start, 0 in displacement coordinates), state (x, v);
* robot under a PD servo, :math:`\\ddot q = K_p (\\theta - q) - K_d \\dot q`, theta_R = q; state (x, v, q, q').

:func:`weights_locally_stable` is the test the fit makes on every weight vector it tries
(``FitSettings.stable_weights``); the proofs package reports the same Jacobians as evidence.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..codegen import compiled_functions
from ..dynamics import dof_function, robot_function
from ..params import PAPER, SCREENING_GAINS, TFSParams

__all__ = ["SCREENING_GAINS", "RE_TOL", "jacobian_functions", "jacobian_evaluators", "equilibria",
           "mixture_jacobians", "weights_locally_stable"]


RE_TOL = 1e-9
"""An eigenvalue's real part counts as > 0 above this, relative to the spectral radius (at least 1)."""


@functools.lru_cache(maxsize=64)
def jacobian_functions(n: int) -> tuple[ca.Function, ca.Function]:
    """Jacobians of the mixture with the robot blocked and of the mixture with a PD servo, from the graphs.

    Parameters
    ----------
    n : int
        Number of primitives N.

    Returns
    -------
    J_blocked : casadi.Function
        ``(x, v, theta_R, w, G, tau, gamma, eps, beta, mu) -> d(x', v')/d(x, v)``, shape (2N, 2N).
    J_servo : casadi.Function
        ``(x, v, q, qd, w, G, tau, gamma, eps, beta, mu, Kp, Kd) -> d(x', v', q', q'')/d(x, v, q, q')``,
        shape (2N + 2, 2N + 2).
    """
    f = dof_function(n, feedback=True)
    x, v, w, tau = (ca.SX.sym(s, n) for s in ("x", "v", "w", "tau"))
    G, thR, gamma, eps, beta, mu, q, qd, kp, kd = (
        ca.SX.sym(s) for s in ("G", "theta_R", "gamma", "eps", "beta", "mu", "q", "qd", "Kp", "Kd"))
    pars = [w, G, tau, gamma, eps, beta, mu]
    xd, vd, theta, _ = f(x, v, w, G, thR, tau, gamma, eps, beta, mu)
    z = ca.vertcat(x, v)
    J_blocked = ca.Function("J_blocked", [x, v, thR] + pars, [ca.densify(ca.jacobian(ca.vertcat(xd, vd), z))])
    xd2, vd2, theta2, _ = f(x, v, w, G, q, tau, gamma, eps, beta, mu)
    qdd = robot_function("pd_servo")(q, qd, theta2, kp, kd)
    z2 = ca.vertcat(x, v, q, qd)
    J_servo = ca.Function("J_servo", [x, v, q, qd] + pars + [kp, kd],
                          [ca.densify(ca.jacobian(ca.vertcat(xd2, vd2, qd, qdd), z2))])
    return J_blocked, J_servo


@functools.lru_cache(maxsize=64)
def jacobian_evaluators(n: int):
    """The two Jacobians of :func:`jacobian_functions` as callables returning ndarrays.

    The graphs' generated C code (a fit checks every piece it tries, thousands per recording set), or CasADi's
    evaluation of the same graphs without a C compiler.
    """
    funcs = jacobian_functions(n)
    compiled = compiled_functions(f"tfs_tier2_jac_n{n}", funcs, what="the tier-2 Jacobians")
    if compiled is not None:
        return tuple(lambda *a, c=c: c(*a)[0] for c in compiled)
    return tuple(lambda *a, f=f: np.array(f(*a)) for f in funcs)


def equilibria(w, G, beta, mu, theta_R):
    """The equilibria of the two loops.

    Parameters
    ----------
    w : array_like, shape (N,)
        Weights [-].
    G : float
        Goal displacement [rad].
    beta, mu : float
        Coupling constants [1/s].
    theta_R : float
        Where the blocked robot is held [rad, displacement coordinates].

    Returns
    -------
    c : float
        Blocked robot: every :math:`x_i = c = (\\beta G + \\mu \\theta_R) / (\\beta + \\mu \\sum w)` (NaN when the
        denominator is 0).
    q : float
        PD servo: :math:`x_i = G` and :math:`q = G \\sum w`.
    """
    s = float(np.sum(w))
    c = (beta * G + mu * theta_R) / (beta + mu * s) if beta + mu * s != 0 else np.nan
    return c, s * G


def mixture_jacobians(w, tau, G, params: TFSParams = PAPER, *, kp=SCREENING_GAINS.kp_per_s2,
                      kd=SCREENING_GAINS.kd_per_s, theta_R_blocked=0.0):
    """Jacobians (blocked robot, PD servo) at the equilibria.

    Parameters
    ----------
    w, tau : array_like, shape (N,)
        Weights [-], time constants [1/s].
    G : float
        Goal displacement [rad].
    params : TFSParams
        gamma, eps, beta and mu (its tau is not used).
    kp, kd : float
        PD servo gains [1/s^2], [1/s].
    theta_R_blocked : float
        Where the blocked robot is held [rad] (default 0: the piece's start posture).

    Returns
    -------
    J_blocked : ndarray, shape (2N, 2N)
    J_servo : ndarray, shape (2N + 2, 2N + 2)
    """
    w = np.asarray(w, dtype=float)
    tau = np.asarray(tau, dtype=float)
    n = w.size
    Jb, Js = jacobian_evaluators(n)
    c, theta_s = equilibria(w, G, params.beta, params.mu, theta_R_blocked)
    pars = [w, G, tau, params.gamma, params.eps, params.beta, params.mu]
    jb = Jb(np.full(n, c), np.zeros(n), theta_R_blocked, *pars)
    js = Js(np.full(n, G), np.zeros(n), theta_s, 0.0, *pars, kp, kd)
    return jb, js


def weights_locally_stable(w, G, params: TFSParams = PAPER, *, kp=SCREENING_GAINS.kp_per_s2,
                           kd=SCREENING_GAINS.kd_per_s, tau=None) -> bool:
    """Whether the mu-coupled mixture has a stable linearisation, blocked at its start and with a PD servo.

    Lyapunov's indirect method in floats: every eigenvalue of both Jacobians of :func:`mixture_jacobians` has a
    real part below ``RE_TOL`` times the spectral radius (at least 1). The fit's screening of every weight vector
    it tries (``FitSettings.stable_weights``); it looks at one hold angle only.

    Parameters
    ----------
    w : array_like, shape (N,)
        Weights [-].
    G : float
        Goal displacement [rad].
    params : TFSParams
        The piece's parameters.
    kp, kd : float
        PD servo gains [1/s^2], [1/s] (default :data:`SCREENING_GAINS`).
    tau : array_like, shape (N,), optional
        Time constants [1/s] (default ``params.tau``).

    Returns
    -------
    bool
        True when both linearisations are stable (and their eigenvalues finite).
    """
    tau = params.tau if tau is None else tau
    jb, js = mixture_jacobians(w, tau, G, params, kp=kp, kd=kd)
    for J in (jb, js):
        lam = np.linalg.eigvals(J)
        if not np.all(np.isfinite(lam)) or lam.real.max() > RE_TOL * max(1.0, float(np.abs(lam).max())):
            return False
    return True
