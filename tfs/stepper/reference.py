"""An adaptive reference solution of one DOF's mixture (CasADi cvodes), independent of the stepper."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import dynamics
from ..params import TFSParams

__all__ = ["reference_rollout", "ReferenceRollout"]


@dataclass(frozen=True)
class ReferenceRollout:
    """The reference solution of one DOF's mixture on a time grid (:func:`reference_rollout`).

    Angles are displacement coordinates (relative to the segment start).

    Parameters
    ----------
    x : ndarray, shape (T, N)
        The primitives' positions [rad].
    v : ndarray, shape (T, N)
        The primitives' velocities [rad/s].
    theta : ndarray, shape (T,)
        The mixture's plan, ``x @ w`` [rad].
    theta_dot : ndarray, shape (T,)
        Its velocity, ``v @ w`` [rad/s].
    """

    x: np.ndarray
    v: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray


def reference_rollout(params: TFSParams, *, G, w, t_s, x0=None, v0=None, theta_R=None,
                      rtol: float = 1e-10, atol: float = 1e-12) -> ReferenceRollout:
    """Adaptive reference solution (CasADi cvodes, BDF) of one DOF's mixture on the grid ``t_s``.

    Parameters
    ----------
    params : TFSParams
        The mixture's parameters.
    G : float
        Goal displacement [rad].
    w : array_like, shape (N,)
        Weights.
    t_s : array_like, shape (T,)
        Increasing times [s]; t_s[0] is the start.
    x0, v0 : array_like, shape (N,), optional
        Initial state (default rest at 0).
    theta_R : float or None
        A constant realised angle (displacement coordinates); None for theta_R = theta.
    rtol, atol : float
        cvodes' relative and absolute tolerances.

    Returns
    -------
    ReferenceRollout
        ``x``, ``v`` of shape (T, N) and ``theta``, ``theta_dot`` of shape (T,).
    """
    n = params.n_primitives
    t_s = np.asarray(t_s, dtype=float)
    f = dynamics.dof_function(n, feedback=theta_R is not None)
    x, v = ca.SX.sym("x", n), ca.SX.sym("v", n)
    p = ca.SX.sym("p", n + 2)  # w, G, theta_R
    xd, vd, _, _ = f(x, v, p[:n], p[n], p[n + 1], ca.DM(params.tau), params.gamma, params.eps, params.beta,
                     params.mu)
    dae = {"x": ca.vertcat(x, v), "p": p, "ode": ca.vertcat(xd, vd)}
    integ = ca.integrator("tfs_reference", "cvodes", dae, float(t_s[0]), t_s[1:] if t_s.size > 1 else t_s,
                          {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000})
    y0 = np.concatenate([np.zeros(n) if x0 is None else np.asarray(x0, float),
                         np.zeros(n) if v0 is None else np.asarray(v0, float)])
    pv = np.concatenate([np.asarray(w, float), [float(G), 0.0 if theta_R is None else float(theta_R)]])
    sol = np.asarray(integ(x0=y0, p=pv)["xf"]).T
    if t_s.size > 1:
        sol = np.vstack([y0, sol])
    else:
        sol = y0[None, :]
    xs, vs = sol[:, :n], sol[:, n:]
    wv = np.asarray(w, float)
    return ReferenceRollout(x=xs, v=vs, theta=xs @ wv, theta_dot=vs @ wv)
