"""The computed-torque cascade obligation (proofs.cascade): the error energy matrix and the dissipation inequality
on the band, against floats of the actual dynamics."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from proofs import Verdict
from proofs.cascade import cascade_certificate, error_energy_matrix, piece_cascade
from proofs.pieces import PieceSystem
from tfs.params import SERVO_GAINS, TFSParams

PARAMS = TFSParams(n_primitives=4, tau_min=15.0, tau_max=150.0)


def _system(G):
    return PieceSystem.from_params(np.array([0.4, 0.3, 0.2, 0.1]), PARAMS, G=G, theta_switch_rad=0.0,
                                   hold_rad=(0.0, 1.0))


def test_error_energy_is_the_integral_of_e_squared():
    W, ok = error_energy_matrix(SERVO_GAINS)
    assert ok
    kp, kd = SERVO_GAINS.kp_per_s2, SERVO_GAINS.kd_per_s
    xi0 = np.array([0.02, -0.5])
    sol = solve_ivp(lambda t, z: [z[1], -kd * z[1] - kp * z[0], z[0] ** 2], (0, 2.0), [*xi0, 0.0],
                    rtol=1e-11, atol=1e-14)
    Wf = np.array([[float(v) for v in r] for r in W])
    assert np.isclose(sol.y[2, -1], xi0 @ Wf @ xi0, rtol=1e-6)


def test_dissipation_inequality_holds_on_the_band_in_floats():
    sys = _system(0.8)
    ok, ev = piece_cascade(sys)
    assert ok and ev["energy_threshold_rad2s"] > 0
    rng = np.random.default_rng(0)
    G, beta, mu, Y, k = sys.G, sys.beta, sys.mu, ev["Y_rad"], ev["k_max"]
    for _ in range(2000):
        y, v, e = rng.uniform(-Y, Y), rng.uniform(-5, 5), rng.uniform(-1, 1)
        x = G + y
        tau = rng.choice(sys.tau)
        c = tau * (sys.gamma + x * x / (G * G + sys.eps))
        vdot = c * (-v - beta * y + mu * e)
        p = v + beta * y
        Vdot = 2 * p * (vdot + beta * v) + 2 * beta ** 2 * y * v
        assert Vdot <= k * (mu * e) ** 2 + 1e-9 * (1 + abs(Vdot))


def test_a_tiny_move_is_not_covered_and_the_model_obligation_is_open():
    small = _system(1e-3 * np.sqrt(PARAMS.eps))
    ok, ev = piece_cascade(small)
    assert not ok and "band" in ev["why"]
    cert = cascade_certificate([("a", _system(0.8)), ("b", small)])
    assert cert.verdict is Verdict.OPEN and cert.evidence["pieces_covered"] == 1
    assert cascade_certificate([("a", _system(0.8)), ("c", _system(-0.5))]).verdict is Verdict.PROVED


def _g_for_ratio(r):
    """G with tau_min a(G) = r beta (a(G) = gamma + G^2 / (G^2 + eps))."""
    q = r * PARAMS.beta / PARAMS.tau_min - PARAMS.gamma  # = G^2 / (G^2 + eps)
    return float(np.sqrt(q * PARAMS.eps / (1 - q)))


def test_a_move_between_beta_and_2_beta_is_covered_and_its_dissipation_holds():
    from proofs.cascade import C_LO_REL

    sys = _system(_g_for_ratio(1.5))
    ok, ev = piece_cascade(sys)
    assert ok, ev
    rng = np.random.default_rng(1)
    G, beta, mu, Y, k = sys.G, sys.beta, sys.mu, ev["Y_rad"], ev["k_max"]
    for _ in range(2000):
        y, v, e = rng.uniform(-Y, Y), rng.uniform(-5, 5), rng.uniform(-1, 1)
        c = rng.choice(sys.tau) * (sys.gamma + (G + y) ** 2 / (G * G + sys.eps))
        assert c >= float(C_LO_REL) * beta * (1 - 1e-12)
        p = v + beta * y
        Vdot = 2 * p * (c * (-v - beta * y + mu * e) + beta * v) + 2 * beta ** 2 * y * v
        assert Vdot <= k * (mu * e) ** 2 + 1e-9 * (1 + abs(Vdot))
    below = piece_cascade(_system(_g_for_ratio(float(C_LO_REL) * 0.99)))
    assert not below[0] and "band" in below[1]["why"]
