"""Exact per-piece verdicts (proofs.pieces, tfs.stability.exact): formulas against numerics, witnesses against
simulation, and mutations of the dynamics that the checks must catch."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from tests.support import scaled_examples

import tfs.dynamics
from proofs import Verdict
from tfs.stability import exact as X
from proofs.pieces import (PieceSystem, _structure, decide_blocked, decide_computed_torque, decide_servo,
                           fit_piece_proved, structure_obligation)
from tfs.params import PAPER, SERVO_GAINS, TFSParams
from tfs.stepper import reference_rollout
from tests.strategies import finite, fitted_pieces

COUNTEREXAMPLE = dict(w=np.array([5.0, -4.0]), params=TFSParams(n_primitives=2, tau_min=15.0, tau_max=150.0), G=1.0)


def _system(w, params, G, hold=(-1.0, 1.0), theta_switch=0.0):
    return PieceSystem.from_params(w, params, G=G, theta_switch_rad=theta_switch, hold_rad=hold)


def _A(alpha, w, tau, beta, mu):
    n = len(w)
    T = np.diag(tau)
    K = beta * np.eye(n) + mu * np.outer(np.ones(n), w)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-alpha * T @ K, -alpha * T]])


@pytest.mark.parametrize("alpha", [0.005, 0.3, 7.0, 900.0])
def test_characteristic_polynomials_match_the_matrices(alpha):
    rng = np.random.default_rng(1)
    w = rng.normal(size=6)
    w += (1 - w.sum()) / 6
    tau = np.geomspace(15, 2000, 6)
    roots = np.roots([float(c) for c in reversed(X.blocked_charpoly(alpha, w, tau, 4.0, 3.0))])
    eig = np.linalg.eigvals(_A(alpha, w, tau, 4.0, 3.0))
    assert np.allclose(np.sort_complex(roots), np.sort_complex(eig), rtol=1e-6, atol=1e-6 * np.abs(eig).max())
    roots = np.roots([float(c) for c in reversed(X.servo_charpoly(alpha, w, tau, 4.0, 3.0, 3600.0, 120.0))])
    eig = np.linalg.eigvals(X.servo_matrix_float(alpha, w, tau, 4.0, 3.0, 3600.0, 120.0))
    assert np.allclose(np.sort_complex(roots), np.sort_complex(eig), rtol=1e-6, atol=1e-6 * np.abs(eig).max())


@given(roots=st.lists(st.tuples(st.floats(-5, 5, **finite), st.floats(0, 5, **finite)), min_size=1, max_size=6))
def test_routh_counts_right_half_plane_roots(roots):
    poly = np.array([1.0])
    for re, im in roots:
        re = round(re, 3) or 0.25
        im = round(im, 3)
        poly = np.polymul(poly, [1.0, -2 * re, re * re + im * im] if im else [1.0, -re])
    expected = sum((2 if round(im, 3) else 1) for re, im in roots if (round(re, 3) or 0.25) > 0)
    assert X.routh_rhp_count(list(reversed(poly.tolist()))) == expected


def test_exact_positive_definite_rejects_indefinite_and_near_singular():
    assert X.positive_definite([[X.exact(2), X.exact(1)], [X.exact(1), X.exact(2)]])[0]
    assert not X.positive_definite([[X.exact(1), X.exact(2)], [X.exact(2), X.exact(1)]])[0]
    tiny = X.exact(1) / (10**40)
    assert X.positive_definite([[X.exact(1), X.exact(0)], [X.exact(0), tiny]])[0]  # exact LDL decides it
    assert not X.positive_definite([[X.exact(1), X.exact(1)], [X.exact(1), X.exact(1) - tiny * tiny]])[0]


def test_signed_weight_counterexample_is_refuted_with_a_hold_that_does_not_settle():
    ce = COUNTEREXAMPLE
    sys = _system(ce["w"], ce["params"], ce["G"])
    verdict, ev, witness = decide_blocked(sys)
    assert verdict is Verdict.REFUTED and witness["rhp_roots_exact"] >= 1
    hold = witness["hold_rad"]
    assert sys.hold_rad[0] <= hold <= sys.hold_rad[1]
    t = np.linspace(0.0, 20.0, 2001)
    x0 = np.full(2, (4 * ce["G"] + 3 * hold) / (4 + 3 * ce["w"].sum())) + 1e-3  # a kick off the equilibrium
    th = reference_rollout(ce["params"], G=ce["G"], w=ce["w"], t_s=t, x0=x0, theta_R=hold).theta
    late = th[t > 15.0]
    assert np.ptp(late) > 1e-2  # it keeps swinging: no settling
    assert decide_servo(sys)[0] is Verdict.PROVED  # the servo stabilises it (VERIFICATION.md)


def test_positive_weights_are_proved_for_every_hold():
    sys = _system(np.full(20, 0.05), PAPER, 0.3, hold=(-3.0, 3.0))
    verdict, ev, _ = decide_blocked(sys)
    assert verdict is Verdict.PROVED and "every hold" in ev["certificate"]
    assert fit_piece_proved(np.full(20, 0.05), 0.3, PAPER)
    assert decide_computed_torque(sys, SERVO_GAINS)[0] is Verdict.PROVED


KICK_REL = 1e-6
"""Initial offset from the held equilibrium, relative to the piece's scale sqrt(eps / eps_rel)."""


@given(piece=fitted_pieces(), hold=st.floats(-0.5, 0.5, **finite))
@example(piece=(PAPER, 1.0, np.full(20, 0.05), 0.0), hold=0.2)
@scaled_examples(0.13)  # each example decides a piece exactly and simulates it
def test_proved_pieces_settle_held_anywhere_and_refuted_witnesses_do_not(piece, hold):
    """theta_R != theta: the robot held at an angle of the interval. From a kick off footnote 1's equilibrium
    (x_i = (beta G + mu h) / (beta + mu sum w)) a PROVED piece settles back (within 12 of its slowest time
    constants); a REFUTED witness hold leaves it (within 12 e-foldings of its unstable root)."""
    params, G, w, v0 = piece
    scale = float(np.sqrt(params.eps / 0.005))
    sys = _system(w, params, G, hold=(-scale, scale))
    verdict, _, witness = decide_blocked(sys)
    if verdict is Verdict.OPEN:
        return
    h = hold * scale if verdict is Verdict.PROVED else witness["hold_rad"]
    c = (params.beta * G + params.mu * h) / (params.beta + params.mu * w.sum())
    alpha = params.gamma + c * c / (G * G + params.eps)
    re = float(np.linalg.eigvals(_A(alpha, w, params.tau, params.beta, params.mu)).real.max())
    t = np.linspace(0.0, 12.0 / abs(re), 200)
    kick = KICK_REL * scale
    r = reference_rollout(params, G=G, w=w, t_s=t, x0=np.full(w.size, c + kick), theta_R=h)
    err = np.abs(r.theta - w.sum() * c)
    if verdict is Verdict.PROVED:
        assert re < 0 and err[-1] <= 1e-3 * kick * max(1.0, float(np.abs(w).sum()))
    else:
        assert re > 0 and err.max() > 100 * kick


def test_structure_lemma_holds_on_the_graph():
    assert structure_obligation(3).check().verdict is Verdict.PROVED


def _mutated(monkeypatch, rhs):
    monkeypatch.setattr(tfs.dynamics, "primitive_rhs", rhs)
    for f in (tfs.dynamics.primitive_function, tfs.dynamics.dof_function, _structure):
        f.cache_clear()
    from tfs.stability import jacobians

    jacobians.jacobian_functions.cache_clear()
    jacobians.jacobian_evaluators.cache_clear()


@pytest.fixture
def restore_graphs():
    yield
    from tfs.stability import jacobians

    for f in (tfs.dynamics.primitive_function, tfs.dynamics.dof_function, _structure, jacobians.jacobian_functions,
              jacobians.jacobian_evaluators):
        f.cache_clear()


@pytest.mark.parametrize("mutation", ["flipped_mu", "wrong_beta", "dropped_coupling"])
def test_mutated_dynamics_are_caught(monkeypatch, restore_graphs, mutation):
    original = tfs.dynamics.primitive_rhs

    def rhs(x, v, G, theta_R, theta, tau, gamma, eps, beta, mu):
        if mutation == "flipped_mu":
            return original(x, v, G, theta_R, theta, tau, gamma, eps, beta, -mu)
        if mutation == "wrong_beta":
            return original(x, v, G, theta_R, theta, tau, gamma, eps, 1.5 * beta, mu)
        return original(x, v, G, theta_R, theta_R, tau, gamma, eps, beta, mu)  # theta_R - theta dropped

    _mutated(monkeypatch, rhs)
    assert structure_obligation(2).check().verdict is not Verdict.PROVED


def test_flipped_mu_changes_where_a_held_piece_settles(monkeypatch, restore_graphs):
    """The held equilibrium is footnote 1's only with the right sign of mu (a convergence test with theta_R != theta
    that a flipped mu fails)."""
    params, G, w, hold = PAPER, 0.5, np.full(20, 0.05), 0.2
    t = np.linspace(0.0, 30.0, 301)
    good = reference_rollout(params, G=G, w=w, t_s=t, theta_R=hold).theta[-1]
    assert good == pytest.approx((4 * G + 3 * hold) / 7, abs=1e-6)
    original = tfs.dynamics.primitive_rhs
    _mutated(monkeypatch, lambda x, v, G_, tR, th, tau, gam, eps, beta, mu: original(x, v, G_, tR, th, tau, gam, eps,
                                                                                   beta, -mu))
    bad = reference_rollout(params, G=G, w=w, t_s=t, theta_R=hold).theta[-1]
    assert abs(bad - (4 * G + 3 * hold) / 7) > 1e-3


@pytest.mark.parametrize("which", ["fit_piece_candidate", "fit_piece_proved"])
def test_fit_never_keeps_a_piece_the_exact_check_does_not_prove(monkeypatch, which):
    """The safeguard ends with the exact check: a screening that passes while the exact check fails still refuses
    (the DOF is refitted with exact checks, then no weights up to the largest ridge are proved: FitError)."""
    import tfs.stability.pieces as P
    from tfs.datasets import bundled, load_recording
    from tfs.model import FitError, FitSettings, fit_model

    monkeypatch.setattr(P, which, lambda *a, **k: False)
    with pytest.raises(FitError, match="proved stable"):
        fit_model(load_recording(bundled()), settings=FitSettings(proved_pieces=True))
