"""Tier 2: per-weight-vector checks, the signed-weight counterexample, falsification of V' <= 0."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from proofs import Verdict
from proofs.tier2 import mixture_jacobians, signed_weight_obligation, verify_model_weights
from tfs.dynamics import lyapunov_function, primitive_function
from tfs.params import PAPER


def test_signed_weight_counterexample_is_refuted():
    c = signed_weight_obligation().check()
    assert c.verdict == Verdict.REFUTED and c.ok
    assert c.evidence["hurwitz_exact"] is False
    assert c.witness["blocked_eigenvalue"][0] == pytest.approx(2.03, abs=0.01)


def test_counterexample_regression_eigenvalue():
    jb, _ = mixture_jacobians([5.0, -4.0], [15.0, 150.0], 1.0, PAPER)
    assert np.max(np.linalg.eigvals(jb).real) == pytest.approx(2.026, abs=1e-3)


def test_verify_model_weights_flags_unstable_and_passes_uniform():
    n = PAPER.n_primitives
    W = np.zeros((2, 1, n))
    W[0, 0] = 1.0 / n
    W[1, 0, 0], W[1, 0, 9] = 5.0, -4.0  # tau_0 = 15 and tau_9 ~ 152: the counterexample's pattern
    certs = verify_model_weights(W, np.array([[1.0], [1.0]]), PAPER)
    assert certs[0].verdict == Verdict.NUMERICALLY_SUPPORTED and certs[0].ok
    assert certs[1].verdict == Verdict.REFUTED and not certs[1].ok
    assert "blocked-robot equilibrium unstable" in certs[1].witness["flag"]


def test_slow_terminal_rate_for_tiny_goal_is_reported():
    n = PAPER.n_primitives
    W = np.full((2, 1, n), 1.0 / n)
    c_big, c_small = verify_model_weights(W, np.array([[1.0], [0.0]]), PAPER)
    assert c_big.evidence["slowest_terminal_rate_per_s"]["unperturbed"] == pytest.approx(4.0, rel=0.01)
    assert c_small.evidence["slowest_terminal_rate_per_s"]["unperturbed"] == pytest.approx(0.0375, rel=0.01)
    assert c_small.evidence["note"]


def test_sum_w_not_one_is_flagged():
    n = PAPER.n_primitives
    W = np.full((1, 1, n), 1.1 / n)
    (c,) = verify_model_weights(W, np.array([[1.0]]), PAPER)
    assert c.verdict == Verdict.REFUTED and "sum w" in c.witness["flag"]


def test_verify_model_weights_validates_shapes():
    with pytest.raises(ValueError, match="shape"):
        verify_model_weights(np.ones((2, 20)), np.ones(2), PAPER)
    with pytest.raises(ValueError, match="goals"):
        verify_model_weights(np.ones((2, 1, 20)), np.ones((3, 1)), PAPER)


RTOL_CANCELLATION = 1e-12  # relative round-off of a sum whose terms cancel (double precision, a few ops)
UNDERFLOW_ABS = 64 * np.finfo(float).smallest_subnormal  # below the normal range round-off is absolute (5e-324 each)
_f = primitive_function()
_V = lyapunov_function()
_jt = None


def _vdot(x, v, G, tau):
    import casadi as ca

    global _jt
    if _jt is None:
        s = [ca.SX.sym(n) for n in ("x", "v", "G", "tau")]
        xd, vd = _f(s[0], s[1], s[2], s[0], s[0], s[3], PAPER.gamma, PAPER.eps, PAPER.beta, PAPER.mu)
        V = _V(s[0], s[1], s[2], s[3], PAPER.gamma, PAPER.eps, PAPER.beta)
        _jt = ca.Function("vdot", s, [ca.jtimes(V, ca.vertcat(s[0], s[1]), ca.vertcat(xd, vd))])
    return float(_jt(x, v, G, tau))


@given(x=st.floats(-5, 5), v=st.floats(-20, 20, allow_subnormal=False), G=st.floats(-3, 3),
       tau=st.floats(PAPER.tau_min, PAPER.tau_max))
@example(x=1.0, v=1.0, G=1.0, tau=15.0)
@example(x=0.0, v=0.0, G=0.0, tau=15.0)
@example(x=0.0, v=-2.2250738585e-313, G=1.0, tau=15.0)  # a subnormal v: V' evaluated as +5e-324
def test_falsify_vdot_nonpositive(x, v, G, tau):
    # V' is a sum of two terms that cancel in part (the beta-term); allow round-off of their size, and below the
    # normal range the absolute round-off of subnormal numbers (a relative bound underflows to 0 there). Drawn v are
    # normal numbers: a subnormal v keeps as little as one bit, each product with it is off by up to its own size,
    # and the cancellation then holds only to an absolute error that grows with the factors (v = 5e-324, x = 0,
    # G = 2.23, tau = 94 gives 3.2e-322); the subnormal example above pins that regime at its own bound.
    a = PAPER.gamma + x**2 / (G**2 + PAPER.eps)
    roundoff = RTOL_CANCELLATION * tau * a * abs(v) * (abs(v) + PAPER.beta * abs(x - G)) + UNDERFLOW_ABS
    assert _vdot(x, v, G, tau) <= roundoff


@given(x=st.floats(-5, 5), v=st.floats(-20, 20), G=st.floats(-3, 3))
@example(x=0.0, v=1.0, G=1.0)
def test_falsify_V_nonnegative(x, v, G):
    assert float(_V(x, v, G, 15.0, PAPER.gamma, PAPER.eps, PAPER.beta)) >= 0.0
