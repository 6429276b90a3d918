"""Learning: constrained batch LS, RLS, the differentiator, and bad input."""

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from tests.support import scaled_examples

from tfs import PAPER
from tfs.learning import (LearningError, RecursiveLeastSquares, fit_constrained, primitive_regressors,
                          savgol_velocity)
from tfs.primitive import MovementPrimitive


def _minimum_jerk(T_s=1.5, rate=100.0, a=0.0, b=1.0):
    s = np.arange(int(T_s * rate) + 1) / (T_s * rate)
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def test_constrained_fit_is_the_kkt_solution():
    rng = np.random.default_rng(0)
    Phi, y = rng.normal(size=(200, 8)), rng.normal(size=200)
    w = fit_constrained(Phi, y)
    kkt = np.block([[2 * Phi.T @ Phi, np.ones((8, 1))], [np.ones((1, 8)), np.zeros((1, 1))]])
    sol = np.linalg.solve(kkt, np.concatenate([2 * Phi.T @ y, [1.0]]))
    np.testing.assert_allclose(w, sol[:8], rtol=1e-9, atol=1e-10)
    assert abs(w.sum() - 1.0) < 1e-14


RLS_T, RLS_N = 150, 6
#: Orthogonal regressors (DCT-II columns, each of norm sqrt(T / 2) = 8.7): a drawn perturbation of spectral norm
#: below 0.25 sqrt(T N) = 7.5 keeps Phi of full rank (Weyl), so the batch and the recursive fits are both defined.
_DCT = np.cos(np.pi * np.outer(np.arange(RLS_T) + 0.5, np.arange(RLS_N) + 0.5) / RLS_T)


@given(perturbation=arrays(np.float64, (RLS_T, RLS_N), elements=st.floats(-0.25, 0.25)),
       true_w=arrays(np.float64, RLS_N, elements=st.floats(0.01, 1.0)),
       noise=arrays(np.float64, RLS_T, elements=st.floats(-0.01, 0.01)), forgetting=st.just(1.0))
@example(perturbation=np.zeros((RLS_T, RLS_N)), true_w=np.ones(RLS_N), noise=np.zeros(RLS_T), forgetting=1.0)
def test_rls_equals_constrained_batch_on_stationary_data(perturbation, true_w, noise, forgetting):
    Phi = _DCT + perturbation
    y = Phi @ (true_w / true_w.sum()) + noise
    N = RLS_N
    delta = 1e-3
    rls = RecursiveLeastSquares(N, forgetting=forgetting, delta=delta).update_many(Phi, y)
    np.testing.assert_allclose(rls.w, fit_constrained(Phi, y, ridge=delta), rtol=1e-8, atol=1e-9)
    assert abs(rls.w.sum() - 1.0) < 1e-12


def test_rls_equals_batch_on_real_primitive_regressors():
    theta = _minimum_jerk(T_s=1.2)
    for method in ("batch", "rls"):
        mp = MovementPrimitive.fit(theta, rate_hz=100, method=method)
        if method == "batch":
            w_batch = mp.weights
    np.testing.assert_allclose(mp.weights, w_batch, atol=1e-8)


def test_rls_tracks_changing_data_with_forgetting():
    rng = np.random.default_rng(4)
    N = 4
    w1, w2 = np.array([0.7, 0.1, 0.1, 0.1]), np.array([0.1, 0.1, 0.1, 0.7])
    Phi = rng.normal(size=(600, N))
    y = np.concatenate([Phi[:300] @ w1, Phi[300:] @ w2])
    slow = RecursiveLeastSquares(N, forgetting=1.0).update_many(Phi, y)
    fast = RecursiveLeastSquares(N, forgetting=0.95).update_many(Phi, y)
    assert np.linalg.norm(fast.w - w2) < 1e-6 < np.linalg.norm(slow.w - w2)


def test_savgol_is_exact_on_cubics_and_robust_to_quantisation_noise():
    rate = 100.0
    t = np.arange(300) / rate
    theta = 0.3 * t**3 - t**2 + 0.5 * t
    np.testing.assert_allclose(savgol_velocity(theta, rate), 0.9 * t**2 - 2 * t + 0.5, atol=1e-9)
    clean = _minimum_jerk(T_s=2.0)
    q = np.round(clean / (2 * np.pi / 4096)) * (2 * np.pi / 4096)  # 12-bit quantisation over a full turn
    true = np.gradient(clean, 1 / rate)
    rms = lambda e: np.sqrt(np.mean(e**2))  # noqa: E731
    err_sg = rms(savgol_velocity(q, rate) - true)
    err_fd = rms(np.gradient(q, 1 / rate) - true)
    assert err_sg < 0.6 * err_fd  # measured: 0.017 vs 0.034 rad/s


def test_fit_reproduces_a_smooth_reach():
    theta = _minimum_jerk(T_s=1.5, a=0.2, b=1.4)
    mp = MovementPrimitive.fit(theta, rate_hz=100)
    ro = mp.rollout(duration_s=1.5, rate_hz=100, substeps=4)
    rmse = np.sqrt(np.mean((ro.theta[:, 0] - theta) ** 2))
    assert rmse / np.ptp(theta) < 0.005
    assert abs(mp.weights.sum() - 1) < 1e-12
    assert abs(mp.final_posture[0] - 1.4) < 1e-12


@given(offset=st.floats(-3, 3, allow_nan=False))
@example(offset=0.0)
@scaled_examples(1 / 6)  # each example fits a primitive
def test_fit_is_invariant_under_translation_of_the_recording(offset):
    theta = _minimum_jerk(T_s=1.3, a=-0.4, b=0.9)
    a = MovementPrimitive.fit(theta, rate_hz=100)
    b = MovementPrimitive.fit(theta + offset, rate_hz=100)
    np.testing.assert_allclose(b.start, a.start + offset, atol=1e-12)
    np.testing.assert_allclose(b.goal, a.goal, atol=1e-12)
    np.testing.assert_allclose(b.weights, a.weights, atol=1e-6)


def test_regressors_do_not_depend_on_weights_and_scale_with_goal():
    x, v = primitive_regressors(PAPER, [1.0, 2.0], n_samples=200, rate_hz=100)
    assert x.shape == (200, 2, 20)
    # large goals: the gain is nearly scale invariant, so x scales with G
    np.testing.assert_allclose(x[:, 1], 2 * x[:, 0], rtol=0.05, atol=0.02)


@pytest.mark.parametrize("bad, match", [
    (np.array([0.0, np.nan] + [1.0] * 50), "NaN"),
    (np.zeros(10), "samples"),
    (np.zeros((5, 5, 5)), "shape"),
])
def test_bad_input_is_rejected(bad, match):
    with pytest.raises(LearningError, match=match):
        MovementPrimitive.fit(bad, rate_hz=100)


@pytest.mark.parametrize("rate", [0.0, -5.0])
def test_bad_rate(rate):
    with pytest.raises(LearningError, match="rate_hz"):
        MovementPrimitive.fit(_minimum_jerk(), rate_hz=rate)


def test_fit_never_returns_nan_for_a_motionless_recording():
    mp = MovementPrimitive.fit(np.full(150, 0.3), rate_hz=100)
    assert np.all(np.isfinite(mp.weights)) and abs(mp.weights.sum() - 1) < 1e-12
    ro = mp.rollout(duration_s=1.0, rate_hz=100)
    np.testing.assert_allclose(ro.theta, 0.3, atol=1e-12)
