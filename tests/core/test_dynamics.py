"""The one CasADi definition: its derived functions agree with each other and with finite differences."""

import casadi as ca
import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st
from tests.support import ATOL_SAME_MATH

from tfs import PAPER, dynamics
from tests.strategies import goals, primitive_states, weights_sum_one


@given(G=goals, w=weights_sum_one(), state=primitive_states(), theta_R=st.floats(-2, 2))
@example(G=1.0, w=np.full(20, 0.05), state=(np.zeros(20), np.zeros(20)), theta_R=0.0)
def test_mixture_field_is_the_primitive_field(G, w, state, theta_R):
    x, v = state
    f = dynamics.vector_field(PAPER, 1)
    xd, vd = (np.asarray(o).ravel() for o in f(x, v, G, theta_R, w))
    prim = dynamics.primitive_function()
    theta = float(w @ x)
    for i in range(20):
        xdi, vdi = prim(x[i], v[i], G, theta_R, theta, PAPER.tau[i], PAPER.gamma, PAPER.eps, PAPER.beta, PAPER.mu)
        assert abs(float(xdi) - xd[i]) <= ATOL_SAME_MATH
        assert abs(float(vdi) - vd[i]) <= ATOL_SAME_MATH * max(1.0, abs(vd[i]))


def test_free_field_equals_feedback_field_with_theta_R_equal_theta():
    rng = np.random.default_rng(0)
    x, v, w = rng.normal(size=20), rng.normal(size=20), rng.dirichlet(np.ones(20))
    free = dynamics.dof_function(20, feedback=False)
    fb = dynamics.dof_function(20, feedback=True)
    args = (x, v, w, 0.7)
    tail = (PAPER.tau, PAPER.gamma, PAPER.eps, PAPER.beta, PAPER.mu)
    out_free = free(*args, 123.0, *tail)  # theta_R input ignored
    out_fb = fb(*args, float(w @ x), *tail)
    for a, b in zip(out_free, out_fb):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    f = dynamics.vector_field(PAPER, 2)
    xs, vs = ca.SX.sym("x", 40), ca.SX.sym("v", 40)
    G, thR, w = np.array([0.8, -0.3]), np.array([0.1, 0.2]), rng.dirichlet(np.ones(20), size=2).ravel()
    out = ca.vertcat(*f(xs, vs, G, thR, w))
    J = ca.Function("J", [xs, vs], [ca.jacobian(out, ca.vertcat(xs, vs))])
    y0 = rng.normal(scale=0.5, size=80)
    Jn = np.asarray(J(y0[:40], y0[40:]))
    g = lambda y: np.concatenate([np.asarray(o).ravel() for o in f(y[:40], y[40:], G, thR, w)])  # noqa: E731
    h = 1e-6
    Jfd = np.column_stack([(g(y0 + h * e) - g(y0 - h * e)) / (2 * h) for e in np.eye(80)])
    np.testing.assert_allclose(Jn, Jfd, rtol=1e-5, atol=1e-4 * np.abs(Jn).max())


def test_equilibrium_and_lyapunov_derivative():
    """At (G, 0) the field vanishes; along the flow V' = -tau * gain * v^2 (eq. 6 corrected), numerically."""
    prim = dynamics.primitive_function()
    V = dynamics.lyapunov_function()
    p = PAPER
    for G in (-1.3, 0.0, 0.02, 2.0):
        xd, vd = prim(G, 0.0, G, 0.0, 0.0, 15.0, p.gamma, p.eps, p.beta, 0.0)
        assert float(xd) == 0.0 and float(vd) == 0.0
    x, v, G, tau = ca.SX.sym("x"), ca.SX.sym("v"), ca.SX.sym("G"), ca.SX.sym("tau")
    xd, vd = prim(x, v, G, 0, 0, tau, p.gamma, p.eps, p.beta, 0)
    Vx = V(x, v, G, tau, p.gamma, p.eps, p.beta)
    Vdot = ca.Function("Vdot", [x, v, G, tau], [ca.jtimes(Vx, ca.vertcat(x, v), ca.vertcat(xd, vd))])
    rng = np.random.default_rng(2)
    for _ in range(50):
        xv, vv, Gv, tv = rng.normal(scale=2), rng.normal(scale=2), rng.normal(), rng.uniform(15, 2000)
        expected = -tv * (p.gamma + xv**2 / (Gv**2 + p.eps)) * vv**2
        assert abs(float(Vdot(xv, vv, Gv, tv)) - expected) <= 1e-9 * max(1.0, abs(expected))
