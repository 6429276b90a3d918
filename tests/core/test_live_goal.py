"""Goals changed while the planner runs (Planner.set_goal): theta and theta' continuous, the new goal reached,
bad requests refused."""

import numpy as np
import pytest

from tfs import PAPER
from tfs.model import MovementModel, Piece, Segment
from tfs.replay import Planner, ReplayError

N = PAPER.n_primitives


def _model() -> MovementModel:
    """Two DOFs, two segments of 1 s, one piece each, uniform weights."""
    w = np.full(N, 1.0 / N)
    goals = [np.array([0.4, -0.2]), np.array([0.8, 0.1])]
    segs, prev = [], np.zeros(2)
    for k, g in enumerate(goals):
        pieces = tuple((Piece(t_start_s=float(k), duration_s=1.0, goal=float(g[d]), weights=w, params=PAPER),)
                       for d in range(2))
        segs.append(Segment(t_start_s=float(k), duration_s=1.0, start=prev, goal=g, pieces=pieces))
        prev = g
    return MovementModel(joint_names=("a", "b"), rate_hz=100.0, start=np.zeros(2), start_velocity=np.zeros(2),
                         segments=tuple(segs))


def test_final_goal_changed_mid_movement_keeps_theta_and_theta_dot_and_is_reached():
    m = _model()
    p = Planner(m, rate_hz=420.0)
    samples = []
    for k in range(int(1.5 * 420)):  # in the last segment, moving
        samples.append(p.step().theta)
    theta, theta_dot = p.theta, p.theta_dot
    assert abs(theta_dot[0]) > 0.05
    p.set_goal(1.2, dof="a")
    assert np.array_equal(p.theta, theta) and np.array_equal(p.theta_dot, theta_dot)
    np.testing.assert_array_equal(p.goal, [1.2, 0.1])
    nxt = p.step()
    assert np.all(np.abs(nxt.theta - theta) <= np.abs(theta_dot) / 420.0 + 1e-3)  # no jump, one period of motion
    for _ in range(8 * 420):
        s = p.step()
    np.testing.assert_allclose(s.theta, [1.2, 0.1], atol=2e-3)
    assert p.finished
    assert m.goal[0] == 0.8  # the model is not changed


def test_a_sub_goal_ahead_and_the_final_posture_of_every_dof():
    p = Planner(_model())
    for _ in range(30):
        p.step()
    p.set_goal([0.5, -0.3], segment=0)  # the active segment's sub-goal
    p.set_goal([0.9, 0.2])  # the final posture, a piece still to come
    for _ in range(600):
        s = p.step()
    np.testing.assert_allclose(s.theta, [0.9, 0.2], atol=5e-3)
    with pytest.raises(ReplayError, match="has finished segment 0"):
        p.set_goal(0.1, dof=0, segment=0)


@pytest.mark.parametrize("kw, match", [({"goal_rad": 0.1, "dof": "c"}, "unknown DOF"),
                                       ({"goal_rad": 0.1, "dof": 2}, "index in 0..1"),
                                       ({"goal_rad": [0.1], "segment": None}, "2 finite goal"),
                                       ({"goal_rad": np.nan, "dof": 0}, "finite goal"),
                                       ({"goal_rad": 9.0, "dof": 0}, "within 7 rad"),
                                       ({"goal_rad": 0.1, "dof": 0, "segment": 2}, "segment must be")])
def test_bad_goal_changes_are_refused(kw, match):
    with pytest.raises(ReplayError, match=match):
        Planner(_model()).set_goal(**kw)


def test_a_rejoining_planner_refuses_goal_changes():
    with pytest.raises(ReplayError, match="rejoin_rate_per_s"):
        Planner(_model(), rejoin_rate_per_s=10.0).set_goal(0.1, dof=0)
