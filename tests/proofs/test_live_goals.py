"""The obligations of live goals: theta and theta' independent of G on the graph, and the piece at its new goal
decided by the exact per-piece machinery."""

import numpy as np
import pytest

from proofs.live_goals import continuity_obligation, goal_change_certificates, goal_change_system
from proofs.obligations import Verdict
from proofs.pieces import model_piece_systems
from tests.core.test_live_goal import _model


@pytest.mark.parametrize("n", [3, 20])
def test_theta_and_theta_dot_do_not_depend_on_the_goal(n):
    cert = continuity_obligation(n).check()
    assert cert.verdict is Verdict.PROVED
    assert cert.evidence["depends_on_G"] == {"theta": False, "theta_dot": False}
    assert cert.evidence["v_dot_depends_on_G"] is True  # the check can tell a dependence


def test_the_unchanged_goal_is_the_piece_tfs_verify_decides():
    m = _model()
    ref = [s for k, name, j, s in model_piece_systems(m) if name == "b" and k == 1][0]
    sys = goal_change_system(m, "b", 1, m.goal[1])
    assert sys.G == pytest.approx(ref.G) and np.array_equal(sys.weights, ref.weights)


def test_a_new_goal_is_decided_at_its_own_g():
    m = _model()
    certs = goal_change_certificates(m, "a", 1, 1.2, theta_start_rad=0.5)
    assert [c.obligation_id.rsplit(".", 1)[-1] for c in certs[1:]] == ["blocked", "servo", "computed_torque", "step"]
    assert "G 0.7 rad" in certs[1].obligation_id
    assert all(c.verdict is Verdict.PROVED for c in certs)  # positive weights: stable at every hold
    with pytest.raises(ValueError, match="no piece"):
        goal_change_system(m, "c", 1, 0.0)
