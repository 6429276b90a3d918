"""The input-to-state bound of a primitive under a bounded coupling input (proofs/coupling.py)."""

import numpy as np
import pytest

from proofs.coupling import iss_certificate, lyapunov_identity, primitive_iss_bound
from proofs.obligations import Verdict
from proofs.pieces import PieceSystem
from tfs import PAPER
from tfs.stepper import Stepper


def test_identity_holds_on_the_coupled_graph():
    assert lyapunov_identity()


def test_bound_is_class_K_and_holds_in_simulation():
    b = [primitive_iss_bound(15.0, PAPER.gamma, PAPER.eps, PAPER.beta, 0.5, u)["ultimate_rad"]
         for u in (0.0, 0.1, 1.0)]
    assert b[0] == 0 and 0 < b[1] < b[2]
    # one primitive (w = e_i), theta_R = theta, a worst-case-like switching input |C| <= 1: the bound holds
    for i in (0, 10, 19):
        st = Stepper(1, PAPER, rate_hz=420.0)
        w = np.zeros((1, 20))
        w[0, i] = 1.0
        st.configure(G=[0.5], w=w)
        bound = primitive_iss_bound(PAPER.tau[i], PAPER.gamma, PAPER.eps, PAPER.beta, 0.5, 1.0)["ultimate_rad"]
        worst = 0.0
        for k in range(4200):
            C = 1.0 if (k // 200) % 2 else -1.0  # bang-bang at 1 Hz
            st.step(st.theta + C / PAPER.mu)
            if k > 2100:
                worst = max(worst, abs(float(st.theta[0]) - 0.5))
        assert worst <= bound
        assert worst > 0.05  # the input does move it: the bound is not vacuous by accident


def test_certificate_and_a_bad_input():
    piece = PieceSystem.from_params(np.full(20, 0.05), PAPER, G=0.3, theta_switch_rad=0.0, hold_rad=(-3.0, 3.0))
    cert = iss_certificate([("piece", piece)], 2.0)
    assert cert.verdict is Verdict.PROVED and cert.evidence["largest_plan_bound_rad"] > 0
    assert not primitive_iss_bound(15.0, PAPER.gamma, PAPER.eps, PAPER.beta, 0.5, -1.0)["ok"]
    with pytest.raises(Exception):
        primitive_iss_bound(15.0, PAPER.gamma, PAPER.eps, PAPER.beta, 0.5, float("nan"))


def test_model_certificate_covers_every_piece_with_its_running_goal():
    from proofs.coupling import model_iss_certificate
    from tfs.model import MovementModel, Piece, Segment

    w = np.full(PAPER.n_primitives, 1 / PAPER.n_primitives)
    start, goal = np.zeros(2), np.array([1.0, -0.4])
    pieces = tuple((Piece(t_start_s=0.0, duration_s=2.0, goal=float(goal[d]), weights=w, params=PAPER),)
                   for d in range(2))
    model = MovementModel(joint_names=("a", "b"), rate_hz=100.0, start=start, start_velocity=np.zeros(2),
                          segments=(Segment(t_start_s=0.0, duration_s=2.0, start=start, goal=goal, pieces=pieces),))
    small, large = model_iss_certificate(model, 0.1), model_iss_certificate(model, 1.0)
    assert small.verdict is Verdict.PROVED and small.evidence["pieces"] == 2
    assert 0 < small.evidence["largest_plan_bound_rad"] < large.evidence["largest_plan_bound_rad"]
