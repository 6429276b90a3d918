"""The ROS2 step of one DOF's mixture as a CasADi graph, and the rules that cut a period into steps.

ROS2 is the second-order L-stable Rosenbrock-W method of Verwer, Spee, Blom & Hundsdorfer (SIAM J. Sci.
Comput. 20, 1999), with the exact Jacobian:

.. math::

    (I - g h J) k_1 = f(y_n), \\quad (I - g h J) k_2 = f(y_n + h k_1) - 2 k_1, \\quad
    y_{n+1} = y_n + \\tfrac32 h k_1 + \\tfrac12 h k_2, \\quad g = 1 + 1/\\sqrt 2.

For one DOF with theta_R held over the step, :math:`J = \\mathrm{blockdiag}_i [[0, 1], [A_i, B_i]] + u w^T`
(:math:`u_i = \\partial \\dot v_i / \\partial \\theta`, the mu-coupling), so each linear solve costs O(N) with
the Sherman-Morrison formula. A_i, B_i and u_i are CasADi Jacobians of :func:`tfs.dynamics.primitive_rhs`; the
whole step is one SX graph. The embedded first-order solution :math:`y_n + h k_1` gives the local error estimate
:math:`h/2 (k_1 + k_2)`; :func:`next_step_s` and :func:`control_step` choose the steps.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import dynamics

__all__ = ["ros2_step_function", "driver_functions", "jacobian_parts", "next_step_s", "StepChoice", "control_step",
           "GAMMA_ROS2", "MIN_RATE_HZ", "MAX_RATE_HZ", "DEFAULT_MAX_STEP_S", "DEFAULT_TOLERANCE_RAD", "MIN_STEP_S",
           "MAX_STEPS_PER_CALL"]

GAMMA_ROS2 = 1.0 + 1.0 / np.sqrt(2.0)
"""The ROS2 coefficient g = 1 + 1/sqrt(2) (L-stable choice)."""

MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 1.0e6


DEFAULT_MAX_STEP_S = 1.0 / 200.0
"""Longest ROS2 step [s] the stepper takes, whatever the control period (module docstring: how it was chosen)."""

DEFAULT_TOLERANCE_RAD = 1e-7
"""Bound on each step's local error estimate in the plan [rad] (the step is retried shorter above it)."""

MIN_STEP_S = 1e-12
"""A step this short is accepted whatever its error estimate (round-off dominates there) [s]."""

MAX_STEPS_PER_CALL = 200_000
"""A single advance that would need more ROS2 steps (tried) than this is refused (too stiff to serve)."""


def jacobian_parts(n: int, feedback: bool):
    """Symbols and the split Jacobian of one DOF's field: (syms, parts(xs, vs) -> (v', A, B, u)).

    The field is built with theta as an independent symbol, so that its Jacobian splits into the per-primitive
    block [[0, 1], [A_i, B_i]] and the rank-one coupling u w^T through theta = w.x (u = 0 without feedback).
    """
    x, v, w, tau = (ca.SX.sym(s, n) for s in ("x", "v", "w", "tau"))
    G, theta_R, gamma, eps, beta, mu = (ca.SX.sym(s) for s in ("G", "theta_R", "gamma", "eps", "beta", "mu"))
    theta_sym = ca.SX.sym("theta")
    _, vd_open = dynamics.primitive_rhs(
        x, v, G, theta_R if feedback else theta_sym, theta_sym, tau, gamma, eps, beta, mu
    )
    A_open = ca.diag(ca.jacobian(vd_open, x))  # d v_i'/d x_i at fixed theta (diagonal: elementwise field)
    B_open = ca.diag(ca.jacobian(vd_open, v))
    u_open = ca.jacobian(vd_open, theta_sym)  # d v_i'/d theta (zero without feedback)

    def parts(xs, vs):
        """(v', A, B, u) at the state (xs, vs), with theta = w.xs substituted."""
        return ca.substitute([vd_open, A_open, B_open, u_open], [x, v, theta_sym], [xs, vs, ca.dot(w, xs)])

    return (x, v, w, G, theta_R, tau, gamma, eps, beta, mu), parts


_STEP_INPUTS = ["x", "v", "w", "G", "theta_R", "tau", "gamma", "eps", "beta", "mu"]


def _ros2_graph(n_primitives: int, feedback: bool):
    """The ROS2 step's graph: (inputs [*syms, h], x_next, v_next, error, field)."""
    syms, parts = jacobian_parts(int(n_primitives), feedback)
    x, v, w = syms[:3]
    h = ca.SX.sym("h")

    def field(xs, vs):
        return vs, parts(xs, vs)[0]

    _, A, B, u = parts(x, v)
    c = GAMMA_ROS2 * h
    inv_d = 1 / (1 - c * B - c * c * A)
    wu_d = ca.dot(w, u * inv_d)

    def solve(rx, rv):
        """Solve (I - c J) [kx; kv] = [rx; rv] with J = blockdiag([[0,1],[A,B]]) + u w^T (Sherman-Morrison)."""
        q = (rv + c * A * rx) * inv_d
        s = (ca.dot(w, rx) + c * ca.dot(w, q)) / (1 - c * c * wu_d)
        kv = q + (c * s) * (u * inv_d)
        kx = rx + c * kv
        return kx, kv

    fx, fv = field(x, v)
    k1x, k1v = solve(fx, fv)
    gx, gv = field(x + h * k1x, v + h * k1v)
    k2x, k2v = solve(gx - 2 * k1x, gv - 2 * k1v)
    x1 = x + 1.5 * h * k1x + 0.5 * h * k2x
    v1 = v + 1.5 * h * k1v + 0.5 * h * k2v
    # local error estimate: the embedded first-order solution y + h k1 differs from y1 by h/2 (k1 + k2); the largest
    # over the primitives (position, and velocity over the step). It does not depend on the weights, so that the
    # regressors of a fit (stepped with any weights) and the replay of the fitted mixture take the same steps.
    err = 0.5 * h * ca.mmax(ca.fabs(k1x + k2x) + h * ca.fabs(k1v + k2v))
    return [*syms, h], x1, v1, err, field


def _plan_outputs(syms, field, xs, vs):
    """theta, theta_dot, theta_ddot (eqs. 3-4 and the derivative) of the mixture at the state (xs, vs)."""
    w = syms[2]
    _, vd = field(xs, vs)
    return [ca.dot(w, xs), ca.dot(w, vs), ca.dot(w, vd)]


@functools.lru_cache(maxsize=None)
def ros2_step_function(n_primitives: int, *, feedback: bool) -> ca.Function:
    """One ROS2 step of one DOF's mixture as a CasADi SX Function.

    ``tfs_step(x[N], v[N], w[N], G, theta_R, tau[N], gamma, eps, beta, mu, h)
    -> (x_next[N], v_next[N], theta, theta_dot, theta_ddot, error)``

    theta, theta_dot, theta_ddot are the plan (eqs. 3-4 and its derivative) at the *new* state, in
    displacement coordinates; h is the step [s]; error [rad] estimates the step's local error
    (max_i (|e_x_i| + h |e_v_i|), e = the difference to the embedded first-order solution; the plan's is at most
    sum |w| times it). With ``feedback=False`` theta_R = theta (no perturbation) and
    the theta_R input is ignored. theta_R is held constant over the step (zero-order hold of the robot's angle).
    """
    inputs, x1, v1, err, field = _ros2_graph(n_primitives, feedback)
    return ca.Function(
        "tfs_step" if feedback else "tfs_step_free",
        inputs,
        [x1, v1, *_plan_outputs(inputs, field, x1, v1), err],
        [*_STEP_INPUTS, "h"],
        ["x_next", "v_next", "theta", "theta_dot", "theta_ddot", "error"],
    )


@functools.lru_cache(maxsize=None)
def driver_functions(n_primitives: int, feedback: bool) -> tuple[ca.Function, ca.Function]:
    """The two halves of :func:`ros2_step_function` the compiled driver calls: the step alone
    ``(x, v, ..., h) -> (x_next, v_next, error)``, taken as often as the error control needs, and the plan
    ``(x, v, ...) -> (theta, theta_dot, theta_ddot)``, evaluated once per period (the same graph, the same numbers;
    common subexpressions merged)."""
    inputs, x1, v1, err, field = _ros2_graph(n_primitives, feedback)
    tag = "fb" if feedback else "free"
    step = ca.Function(f"tfs_ros2_{tag}", inputs, [x1, v1, err], {"cse": True})
    x, v = inputs[0], inputs[1]
    plan = ca.Function(f"tfs_plan_{tag}", inputs[:-1], _plan_outputs(inputs, field, x, v), {"cse": True})
    return step, plan


@dataclass(frozen=True)
class StepChoice:
    """The next ROS2 step chosen by :func:`next_step_s`.

    Attributes
    ----------
    h_s : float
        Its length [s].
    last : bool
        Whether it ends the stretch.
    """

    h_s: float
    last: bool


def next_step_s(remaining_s: float, proposed_s: float, *, max_step_s: float) -> StepChoice:
    """The stepping rule: the length of the next ROS2 step, and whether it ends the stretch.

    The step is at most ``max_step_s`` and at most ``proposed_s`` (the error controller's proposal,
    :func:`control_step`); a stretch that the next two steps would cover is cut into two equal steps (no sliver
    at its end). The compiled driver applies the same rule (:mod:`tfs.stepper.compiled`).

    Parameters
    ----------
    remaining_s : float
        What is left of the stretch [s].
    proposed_s : float
        The error controller's proposal [s].
    max_step_s : float
        The longest step [s].

    Returns
    -------
    StepChoice
    """
    allowed = min(max_step_s, proposed_s)
    if allowed >= remaining_s * (1.0 - 1e-9):
        return StepChoice(h_s=remaining_s, last=True)
    if remaining_s < 2.0 * allowed:
        return StepChoice(h_s=0.5 * remaining_s, last=False)
    return StepChoice(h_s=allowed, last=False)


def control_step(h_s: float, error_rad: float, tolerance_rad: float) -> float:
    """The error controller: the step to try after a step of ``h_s`` with local error estimate ``error_rad``.

    The estimate is of second order in h (the embedded first-order solution), so h * 0.9 sqrt(tol / err),
    within a factor 0.2 .. 4 of h. The same formula proposes the retry of a rejected step (err > tol).
    """
    fac = 4.0 if error_rad <= 0 else 0.9 * math.sqrt(tolerance_rad / error_rad)
    return h_s * min(4.0, max(0.2, fac))
