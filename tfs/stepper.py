"""Stepping of the stiff TFS at any control rate, to its converged solution; and an adaptive reference solution.

Why a special scheme: the v-equation of eq. (1) relaxes at rate ``tau_i * gain(x_i)``, about 2000 1/s for the
fastest primitive near its goal and far more right after a goal switch to a tiny |G|. At 420 Hz that is
``rate * dt`` of 5 and more: explicit Euler and RK4 diverge. The stepper here is ROS2, the second-order
L-stable Rosenbrock-W method of Verwer, Spee, Blom & Hundsdorfer (SIAM J. Sci. Comput. 20, 1999)::

    (I - g h J) k1 = f(y_n)
    (I - g h J) k2 = f(y_n + h k1) - 2 k1
    y_{n+1} = y_n + 3/2 h k1 + 1/2 h k2,        g = 1 + 1/sqrt(2)

It is of order 2 for any matrix J and L-stable with the exact Jacobian, which is used here: for one DOF with
``theta_R`` held over the step, ``J = blockdiag_i [[0, 1], [A_i, B_i]] + u w^T`` (u_i = d v_i'/d theta, the
mu-coupling), so each linear solve costs O(N) with the Sherman-Morrison formula. An equilibrium of the field is
an exact fixed point of the step (k1 = k2 = 0).

A model is an ODE, whatever the rate it is run at: one ROS2 step per control period has an error that depends on
the period (and a fit to such samples learns it), so each period is cut into as many steps as the solution
needs. The embedded first-order solution y_n + h k1 gives the local error estimate h/2 (k1 + k2) for free; its
largest entry over the primitives, ``max_i (|e_x_i| + h |e_v_i|)``, is kept below ``tolerance_rad`` (1e-7 rad;
independent of the weights, so a fit's regressors and the replay of its mixture take the same steps), a step
above it is retried shorter (:func:`control_step`), and no step is longer than ``max_step_s`` (5 ms)
(:func:`next_step_s`). Chosen by measurement (bench/README.md): at 1e-7 rad the replay of a fitted model at any
rate between 100 Hz and 10 kHz is the cvodes solution to 0.003 deg; at 1e-8 it costs 3x the steps.
``tolerance_rad=math.inf`` gives the fixed-step scheme itself (for its convergence-order test).

The step is *derived* from the one CasADi definition (:mod:`tfs.dynamics`): A_i, B_i and u_i are CasADi
Jacobians of :func:`tfs.dynamics.primitive_rhs`, and the whole step is one SX graph. For speed the graph is
turned into C by CasADi's code generator and compiled once per primitive count (cached on disk); a machine
without a C compiler falls back to evaluating the same graph through CasADi (slower, same numbers to
round-off), with a warning.
"""

from __future__ import annotations

import ctypes
import functools
import math
import warnings

import casadi as ca
import numpy as np

from . import dynamics
from .codegen import compile_library, compiler
from .params import TFSParams, validate_rate_hz

__all__ = ["ros2_step_function", "next_step_s", "control_step", "Stepper", "StepperError", "reference_rollout",
           "StepperWarning", "GAMMA_ROS2", "DEFAULT_MAX_STEP_S", "DEFAULT_TOLERANCE_RAD"]

GAMMA_ROS2 = 1.0 + 1.0 / np.sqrt(2.0)
"""The ROS2 coefficient g = 1 + 1/sqrt(2) (L-stable choice)."""

MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 1.0e6


class StepperWarning(UserWarning):
    """The stepper runs on a slower fallback path."""


DEFAULT_MAX_STEP_S = 1.0 / 200.0
"""Longest ROS2 step [s] the stepper takes, whatever the control period (module docstring: how it was chosen)."""

DEFAULT_TOLERANCE_RAD = 1e-7
"""Bound on each step's local error estimate in the plan [rad] (the step is retried shorter above it)."""

MIN_STEP_S = 1e-12
"""A step this short is accepted whatever its error estimate (round-off dominates there) [s]."""

MAX_STEPS_PER_CALL = 200_000
"""A single advance that would need more ROS2 steps (tried) than this is refused (too stiff to serve)."""


def _jacobian_parts(n: int, feedback: bool):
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
    syms, parts = _jacobian_parts(int(n_primitives), feedback)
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
def _driver_functions(n_primitives: int, feedback: bool) -> tuple[ca.Function, ca.Function]:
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


def next_step_s(remaining_s: float, proposed_s: float, *, max_step_s: float) -> tuple[float, bool]:
    """The stepping rule: the length of the next ROS2 step [s], and whether it ends the stretch.

    The step is at most ``max_step_s`` and at most ``proposed_s`` (the error controller's proposal,
    :func:`control_step`); a stretch that the next two steps would cover is cut into two equal steps (no sliver
    at its end). The compiled driver applies the same rule (``_DRIVER_C``).
    """
    allowed = min(max_step_s, proposed_s)
    if allowed >= remaining_s * (1.0 - 1e-9):
        return remaining_s, True
    if remaining_s < 2.0 * allowed:
        return 0.5 * remaining_s, False
    return allowed, False


def control_step(h_s: float, error_rad: float, tolerance_rad: float) -> float:
    """The error controller: the step to try after a step of ``h_s`` with local error estimate ``error_rad``.

    The estimate is of second order in h (the embedded first-order solution), so h * 0.9 sqrt(tol / err),
    within a factor 0.2 .. 4 of h. The same formula proposes the retry of a rejected step (err > tol).
    """
    fac = 4.0 if error_rad <= 0 else 0.9 * math.sqrt(tolerance_rad / error_rad)
    return h_s * min(4.0, max(0.2, fac))


# ---------------------------------------------------------------------------------------------------------------
# Compiled backend: CasADi's C code of the step graph plus the error-controlled loop over steps and DOFs,
# built once per N and cached.

_DRIVER_C = r"""
#include <math.h>
#include <string.h>
#include "{header}"
/* Advance every DOF by h (row d = DOF d, N entries of x, v, in place) in ROS2 steps chosen by the rule of
   tfs.stepper.next_step_s and the error controller of tfs.stepper.control_step. h = 0 only evaluates the outputs.
   Returns 0, 2 (more than max_steps steps tried) or 3 (a non-finite state). */
int tfs_advance_{tag}(int n_dofs, int n, double* x, double* v, const double* w, const double* G,
                      const double* theta_R, const double* tau, const double* gamma, const double* eps,
                      const double* beta, const double* mu, double h, double max_step,
                      double tolerance, double min_step, long long max_steps, double* theta, double* theta_dot,
                      double* theta_ddot) {{
    casadi_int sz_arg, sz_res, sz_iw, sz_w, pa, pr, pi, pw;
    {fname}_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    {pname}_work(&pa, &pr, &pi, &pw);
    if (pa > sz_arg) sz_arg = pa;
    if (pr > sz_res) sz_res = pr;
    if (pi > sz_iw) sz_iw = pi;
    if (pw > sz_w) sz_w = pw;
    const casadi_real* arg[sz_arg > 11 ? sz_arg : 11];
    casadi_real* res[sz_res > 3 ? sz_res : 3];
    casadi_real* pres[sz_res > 3 ? sz_res : 3];
    casadi_int iw[sz_iw > 0 ? sz_iw : 1];
    casadi_real work[sz_w > 0 ? sz_w : 1];
    double xn[n], vn[n], hs, remaining, proposed, err;
    long long taken = 0;
    for (int d = 0; d < n_dofs; ++d) {{
        arg[0] = x + d * n; arg[1] = v + d * n; arg[2] = w + d * n; arg[3] = G + d; arg[4] = theta_R + d;
        arg[5] = tau + d * n; arg[6] = gamma + d; arg[7] = eps + d; arg[8] = beta + d; arg[9] = mu + d;
        arg[10] = &hs;
        res[0] = xn; res[1] = vn; res[2] = &err;
        pres[0] = theta + d; pres[1] = theta_dot + d; pres[2] = theta_ddot + d;
        remaining = h;
        proposed = max_step;
        while (remaining > 0) {{
            /* the rule of tfs.stepper.next_step_s */
            double allowed = proposed < max_step ? proposed : max_step;
            int last = allowed >= remaining * (1.0 - 1e-9);
            hs = last ? remaining : (remaining < 2.0 * allowed ? 0.5 * remaining : allowed);
            if ({fname}(arg, res, iw, work, 0)) return 1;
            if (++taken > max_steps) return 2;
            /* the controller of tfs.stepper.control_step */
            double fac = err > 0 ? 0.9 * sqrt(tolerance / err) : 4.0;
            fac = fac < 0.2 ? 0.2 : (fac > 4.0 ? 4.0 : fac);
            if (!(err <= tolerance) && hs > min_step) {{  /* rejected (a NaN estimate too): retry shorter */
                proposed = hs * fac;
                continue;
            }}
            for (int i = 0; i < n; ++i) if (!isfinite(xn[i]) || !isfinite(vn[i])) return 3;
            memcpy(x + d * n, xn, sizeof(double) * n);
            memcpy(v + d * n, vn, sizeof(double) * n);
            remaining = last ? 0.0 : remaining - hs;
            proposed = hs * fac;
        }}
        /* the plan at the state reached (h = 0: at the state as it is) */
        if ({pname}(arg, pres, iw, work, 0)) return 1;
    }}
    return 0;
}}

/* n_steps periods of h; theta_R_seq (n_steps x n_dofs) is held over each period (ignored without feedback).
   Records the state after every period, row 0 = initial. */
int tfs_rollout_{tag}(int n_dofs, int n, int n_steps, double* x, double* v, const double* w,
                      const double* G, const double* theta_R_seq, const double* tau, const double* gamma,
                      const double* eps, const double* beta, const double* mu, double h, double max_step,
                      double tolerance, double min_step, long long max_steps, double* out_x,
                      double* out_v, double* out_theta, double* out_theta_dot, double* out_theta_ddot) {{
    const int m = n_dofs * n;
    for (int k = 0; k < n_steps; ++k) {{
        int rc = tfs_advance_{tag}(n_dofs, n, x, v, w, G, theta_R_seq + k * n_dofs, tau, gamma, eps, beta, mu,
                                   h, max_step, tolerance, min_step, max_steps,
                                   out_theta + (k + 1) * n_dofs,
                                   out_theta_dot + (k + 1) * n_dofs, out_theta_ddot + (k + 1) * n_dofs);
        if (rc) return rc;
        if (out_x) memcpy(out_x + (k + 1) * m, x, sizeof(double) * m);
        if (out_v) memcpy(out_v + (k + 1) * m, v, sizeof(double) * m);
    }}
    return 0;
}}
"""

_ERRORS = {1: "the compiled TFS step reported an error",
           2: "the state is too stiff to step: more than {max} ROS2 steps would be needed for one period",
           3: "the TFS state became non-finite (NaN or inf)"}


class StepperError(RuntimeError):
    """The stepper could not advance the state (too stiff, or non-finite); the message says which."""


@functools.lru_cache(maxsize=None)
def _compiled(n_primitives: int):
    """ctypes handles ``{feedback: advance, ("rollout", feedback): rollout}`` for N primitives, or None."""
    pairs = [_driver_functions(n_primitives, fb) for fb in (True, False)]
    funcs = [f for pair in pairs for f in pair]
    stem = f"tfs_step4_n{n_primitives}"
    drivers = "".join(_DRIVER_C.format(header=f"{stem}.h", fname=step.name(), pname=plan.name(),
                                       tag="fb" if fb else "free")
                      for (step, plan), fb in zip(pairs, (True, False)))
    lib = compile_library(stem, funcs, drivers, what="the TFS step")
    if lib is None:
        return None
    handles = {}
    for fb in (True, False):
        fn = getattr(lib, f"tfs_advance_{'fb' if fb else 'free'}")
        fn.restype = ctypes.c_int
        fn.argtypes = ([ctypes.c_int, ctypes.c_int] + [ctypes.c_void_p] * 10 + [ctypes.c_double] * 4
                       + [ctypes.c_longlong] + [ctypes.c_void_p] * 3)
        handles[fb] = fn
        ro = getattr(lib, f"tfs_rollout_{'fb' if fb else 'free'}")
        ro.restype = ctypes.c_int
        ro.argtypes = ([ctypes.c_int] * 3 + [ctypes.c_void_p] * 10 + [ctypes.c_double] * 4 + [ctypes.c_longlong]
                       + [ctypes.c_void_p] * 5)
        handles["rollout", fb] = ro
    handles["lib"] = lib  # keep the library alive
    return handles


# ---------------------------------------------------------------------------------------------------------------


def _validated_rate(rate_hz: float) -> float:
    rate = validate_rate_hz(rate_hz)
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise ValueError(f"rate_hz={rate} is outside the range the stepper serves ({MIN_RATE_HZ:g} to {MAX_RATE_HZ:g} Hz)")
    return rate


def _positive(name: str, value) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


class Stepper:
    """Workspace that advances D DOFs x N primitives by one control period per :meth:`step`.

    The stepper owns its state (``x``, ``v``: shape (D, N), displacement coordinates [rad], [rad/s]) and its
    configuration (``w`` (D, N), ``G`` (D,) [rad], per-DOF parameters). Nothing passed in is written to.

    Every period is cut into ROS2 steps DOF by DOF, by the rule :func:`next_step_s` and the error controller
    :func:`control_step`: no step is longer than ``max_step_s``, and a step whose local error estimate exceeds
    ``tolerance_rad`` is retried shorter.
    The samples are then those of the converged solution of the ODE at every control rate (module docstring).

    Parameters
    ----------
    n_dofs : int
        D, number of degrees of freedom.
    params : TFSParams
        Parameters shared by all DOFs (per-DOF values can be set with :meth:`configure`).
    rate_hz : float
        Control rate; the period is h = 1 / rate_hz [s].
    backend : {"auto", "compiled", "casadi"}
        "auto" compiles the step once (cached) and falls back to CasADi evaluation without a C compiler.
    max_step_s : float
        Longest ROS2 step [s] (default :data:`DEFAULT_MAX_STEP_S`).
    tolerance_rad : float
        Bound on each step's local error estimate in the plan [rad] (default :data:`DEFAULT_TOLERANCE_RAD`);
        ``math.inf`` turns the error control off: every stretch is cut into equal steps of at most ``max_step_s``
        (the fixed-step scheme, for convergence-order tests).
    """

    def __init__(self, n_dofs: int, params: TFSParams, *, rate_hz: float, backend: str = "auto",
                 max_step_s: float = DEFAULT_MAX_STEP_S, tolerance_rad: float = DEFAULT_TOLERANCE_RAD) -> None:
        if isinstance(n_dofs, bool) or not isinstance(n_dofs, (int, np.integer)) or n_dofs < 1:
            raise ValueError(f"n_dofs must be a positive integer, got {n_dofs!r}")
        if backend not in ("auto", "compiled", "casadi"):
            raise ValueError(f"backend must be 'auto', 'compiled' or 'casadi', got {backend!r}")
        self.n_dofs = int(n_dofs)
        self.n_primitives = params.n_primitives
        self.rate_hz = _validated_rate(rate_hz)
        self.h = 1.0 / self.rate_hz
        self.max_step_s = _positive("max_step_s", max_step_s)
        self.tolerance_rad = float(tolerance_rad)
        if not self.tolerance_rad > 0:  # inf: no error control, fixed steps of max_step_s (convergence tests)
            raise ValueError(f"tolerance_rad must be > 0 (inf: fixed steps of max_step_s), got {tolerance_rad!r}")
        D, N = self.n_dofs, self.n_primitives
        self.x = np.zeros((D, N))
        self.v = np.zeros((D, N))
        self.w = np.full((D, N), 1.0 / N)
        self.G = np.zeros(D)
        self.tau = np.tile(params.tau, (D, 1))
        self.gamma = np.full(D, float(params.gamma))
        self.eps = np.full(D, float(params.eps))
        self.beta = np.full(D, float(params.beta))
        self.mu = np.full(D, float(params.mu))
        self.theta = np.zeros(D)
        self.theta_dot = np.zeros(D)
        self.theta_ddot = np.zeros(D)
        self._theta_R = np.zeros(D)
        self._handles = None if backend == "casadi" else _compiled(N)
        if self._handles is None and backend == "compiled":
            raise RuntimeError("backend='compiled' requested but no C compiler could build the step")
        if self._handles is None and backend == "auto" and compiler() is None:
            warnings.warn("no C compiler found: the TFS stepper evaluates its CasADi graph (about 20x slower)",
                          StepperWarning, stacklevel=2)
        self.backend = "compiled" if self._handles is not None else "casadi"
        self._ptrs = tuple(a.ctypes.data for a in (self.x, self.v, self.w, self.G, self._theta_R, self.tau,
                                                    self.gamma, self.eps, self.beta, self.mu))
        self._out_ptrs = tuple(a.ctypes.data for a in (self.theta, self.theta_dot, self.theta_ddot))
        self._observe()

    # -- configuration ------------------------------------------------------------------------------------------
    def configure(self, *, G=None, w=None, params: TFSParams | None = None, dof=None) -> None:
        """Set goals G (D,) [rad], weights w (D, N), and/or parameters (all DOFs, or the DOF index ``dof``).

        The state is kept (a goal switch does not reset the primitives).
        """
        idx = slice(None) if dof is None else dof
        if G is not None:
            G = np.asarray(G, dtype=float)
            self.G[idx] = _finite("G", G)
        if w is not None:
            w = np.asarray(w, dtype=float)
            self.w[idx] = _finite("w", w)
        if params is not None:
            if params.n_primitives != self.n_primitives:
                raise ValueError(f"params.n_primitives={params.n_primitives} does not match the stepper's "
                                 f"{self.n_primitives}")
            self.tau[idx] = params.tau
            self.gamma[idx] = params.gamma
            self.eps[idx] = params.eps
            self.beta[idx] = params.beta
            self.mu[idx] = params.mu
        self._observe()

    def reset(self, x=None, v=None) -> None:
        """Set the state (default: rest at the segment start, x = v = 0)."""
        self.x[...] = 0.0 if x is None else _finite("x", np.asarray(x, dtype=float))
        self.v[...] = 0.0 if v is None else _finite("v", np.asarray(v, dtype=float))
        self._observe()

    # -- stepping -----------------------------------------------------------------------------------------------
    def _check(self, rc: int) -> None:
        if rc:
            raise StepperError(_ERRORS.get(rc, "compiled TFS step failed").format(max=MAX_STEPS_PER_CALL))

    def step(self, theta_R=None, *, h_s: float | None = None) -> None:
        """Advance one period h (or ``h_s`` [s], e.g. to a switch instant inside the period).

        ``theta_R`` (D,) [rad, displacement coordinates] is the realised angle held over the period; None means
        unperturbed (theta_R = theta throughout).
        """
        feedback = theta_R is not None
        if feedback:
            self._theta_R[...] = theta_R
        h = self.h if h_s is None else float(h_s)
        if not (h >= 0 and math.isfinite(h)):
            raise ValueError(f"h_s must be a finite duration >= 0 [s], got {h_s!r}")
        if self._handles is not None:
            self._check(self._handles[feedback](self.n_dofs, self.n_primitives, *self._ptrs, h, self.max_step_s,
                                                self.tolerance_rad, MIN_STEP_S,
                                                MAX_STEPS_PER_CALL, *self._out_ptrs))
        else:
            self._advance_casadi(feedback, h)

    def run(self, n_steps: int, *, substeps: int = 1, theta_R=None, record_state: bool = False) -> dict:
        """Advance ``n_steps`` periods and record the plan after each.

        ``substeps``: at least this many ROS2 steps per period (the stepping rule may take more).
        ``theta_R``: None (unperturbed) or an array (n_steps, D) [rad, displacement coordinates] held over each
        period. Returns ``theta``, ``theta_dot``, ``theta_ddot`` of shape (n_steps + 1, D) (row 0: now) and,
        with ``record_state``, ``x`` and ``v`` of shape (n_steps + 1, D, N).
        """
        n_steps, substeps = int(n_steps), int(substeps)
        if n_steps < 0 or substeps < 1:
            raise ValueError(f"n_steps must be >= 0 and substeps >= 1, got {n_steps}, {substeps}")
        D, N = self.n_dofs, self.n_primitives
        feedback = theta_R is not None
        seq = np.zeros((max(n_steps, 1), D))
        if feedback:
            seq = _finite("theta_R", np.ascontiguousarray(theta_R, dtype=float))
            if seq.shape != (n_steps, D):
                raise ValueError(f"theta_R must have shape (n_steps, n_dofs) = {(n_steps, D)}, got {seq.shape}")
        out = {k: np.empty((n_steps + 1, D)) for k in ("theta", "theta_dot", "theta_ddot")}
        out["theta"][0], out["theta_dot"][0], out["theta_ddot"][0] = self.theta, self.theta_dot, self.theta_ddot
        xs = vs = None
        if record_state:
            xs, vs = np.empty((n_steps + 1, D, N)), np.empty((n_steps + 1, D, N))
            xs[0], vs[0] = self.x, self.v
        max_step = min(self.max_step_s, self.h / substeps)
        if self._handles is not None and n_steps > 0:
            ptr = lambda a: None if a is None else a.ctypes.data  # noqa: E731
            self._check(self._handles["rollout", feedback](
                D, N, n_steps, self._ptrs[0], self._ptrs[1], self._ptrs[2], self._ptrs[3],
                seq.ctypes.data, *self._ptrs[5:], self.h, max_step, self.tolerance_rad,
                MIN_STEP_S, MAX_STEPS_PER_CALL,
                ptr(xs), ptr(vs), out["theta"].ctypes.data, out["theta_dot"].ctypes.data,
                out["theta_ddot"].ctypes.data))
            self.theta[...], self.theta_dot[...], self.theta_ddot[...] = (out[k][-1] for k in
                                                                         ("theta", "theta_dot", "theta_ddot"))
        else:
            for k in range(n_steps):
                if feedback:
                    self._theta_R[...] = seq[k]
                self._advance_casadi(feedback, self.h, max_step)
                out["theta"][k + 1], out["theta_dot"][k + 1], out["theta_ddot"][k + 1] = (
                    self.theta, self.theta_dot, self.theta_ddot)
                if record_state:
                    xs[k + 1], vs[k + 1] = self.x, self.v
        if record_state:
            out["x"], out["v"] = xs, vs
        return out

    def _advance_casadi(self, feedback: bool, h: float, max_step: float | None = None) -> None:
        """The compiled driver's loop, evaluated through CasADi (the fallback without a C compiler)."""
        f = ros2_step_function(self.n_primitives, feedback=feedback)
        max_step = self.max_step_s if max_step is None else max_step
        for d in range(self.n_dofs):
            args = (self.x[d], self.v[d], self.w[d], self.G[d], self._theta_R[d], self.tau[d], self.gamma[d],
                    self.eps[d], self.beta[d], self.mu[d])
            if not h > 0:
                out = f(*args, 0.0)
                self.theta[d], self.theta_dot[d], self.theta_ddot[d] = (float(o) for o in out[2:5])
                continue
            remaining, proposed, taken = h, max_step, 0
            while remaining > 0:
                hs, last = next_step_s(remaining, proposed, max_step_s=max_step)
                out = f(*args, hs)
                taken += 1
                if taken > MAX_STEPS_PER_CALL:
                    self._check(2)
                err = float(out[5])
                proposed = control_step(hs, err, self.tolerance_rad)
                if not err <= self.tolerance_rad and hs > MIN_STEP_S:
                    continue
                xn, vn = np.asarray(out[0]).ravel(), np.asarray(out[1]).ravel()
                if not (np.all(np.isfinite(xn)) and np.all(np.isfinite(vn))):
                    self._check(3)
                self.x[d], self.v[d] = xn, vn
                self.theta[d], self.theta_dot[d], self.theta_ddot[d] = (float(o) for o in out[2:5])
                args = (self.x[d], self.v[d]) + args[2:]
                remaining = 0.0 if last else remaining - hs

    def _observe(self) -> None:
        """theta, theta' (eqs. 3-4) and theta'' at the current state (a zero-length step leaves x, v as they are)."""
        if self._handles is not None:
            self._check(self._handles[False](self.n_dofs, self.n_primitives, *self._ptrs, 0.0, self.max_step_s,
                                             self.tolerance_rad, MIN_STEP_S,
                                             MAX_STEPS_PER_CALL, *self._out_ptrs))
            return
        f = ros2_step_function(self.n_primitives, feedback=False)
        for d in range(self.n_dofs):
            out = f(self.x[d], self.v[d], self.w[d], self.G[d], 0.0, self.tau[d], self.gamma[d], self.eps[d],
                    self.beta[d], self.mu[d], 0.0)
            self.theta[d], self.theta_dot[d], self.theta_ddot[d] = (float(o) for o in out[2:5])


def _finite(name: str, a: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf values; every entry must be finite")
    return a


def reference_rollout(params: TFSParams, *, G, w, t_s, x0=None, v0=None, theta_R=None,
                      rtol: float = 1e-10, atol: float = 1e-12) -> dict:
    """Adaptive reference solution (CasADi cvodes, BDF) of one DOF's mixture on the grid ``t_s``.

    Parameters
    ----------
    G : float — goal displacement [rad]; w : (N,) weights; t_s : (T,) increasing times [s], t_s[0] = start;
    x0, v0 : (N,) initial state (default rest at 0); theta_R : float or None — a constant realised angle
    (displacement coordinates), None for theta_R = theta.

    Returns a dict with ``x``, ``v`` of shape (T, N) and ``theta``, ``theta_dot`` of shape (T,).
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
    return {"x": xs, "v": vs, "theta": xs @ wv, "theta_dot": vs @ wv}
