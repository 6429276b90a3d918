"""Cartesian goals by IK with joint limits, and the sphere obstacle around the hand (robots/ik.py, obstacle.py)."""

import numpy as np
import pytest

from robots.ik import UnreachableTargetError, canonical_limits, hand_goal_model, hand_position, solve_hand_ik
from robots.joint_map import load_joint_map
from robots.models import load_robot
from robots.obstacle import SphereObstacle
from tfs.datasets import bundled, load_recording
from tfs.model import fit_model
from tfs.replay import replay

ARM = ("right_shoulder_flexion", "right_shoulder_abduction", "right_shoulder_rotation", "right_elbow_flexion")


@pytest.fixture(scope="module")
def arm():
    robot = load_robot("human")
    return robot, load_joint_map(robot).select(ARM)


def test_ik_reaches_drawn_targets_within_limits(arm):
    robot, jm = arm
    lo, hi = canonical_limits(robot, jm)
    rng = np.random.default_rng(1)
    start = np.array([-0.1, 0.0, -0.2, 0.3])
    for _ in range(5):
        target = hand_position(robot, jm, np.clip(start + rng.uniform(-0.5, 0.5, 4), lo, hi))
        res = solve_hand_ik(robot, jm, target, start)
        assert res.reached and res.error_m <= 1e-5
        assert np.all(res.theta >= lo) and np.all(res.theta <= hi)
        np.testing.assert_allclose(hand_position(robot, jm, res.theta), target, atol=1e-5)


def test_unreachable_target_names_the_closest_point(arm):
    robot, jm = arm
    res = solve_hand_ik(robot, jm, [1.0, 0.5, 0.2], np.zeros(4))
    assert not res.reached and res.error_m > 0.3
    with pytest.raises(UnreachableTargetError, match=r"closest reachable point is \(.*\) m, \d+\.\d mm away"):
        res.require()


def test_a_learned_reach_goes_to_a_new_hand_target(arm):
    robot, jm = arm
    model = fit_model(load_recording(bundled("ADL007FR1angles.csv")))
    target = hand_position(robot, jm, model.goal) + np.array([0.05, 0.03, 0.04])
    new, res = hand_goal_model(model, robot, jm, target)
    plan = replay(new, rate_hz=100.0, duration_s=new.duration_s + 1.0)
    assert np.linalg.norm(hand_position(robot, jm, plan.theta[-1]) - target) < 1e-3
    jumps = np.abs(np.diff(plan.theta, axis=0)).max()
    assert jumps < 0.05  # continuous plan (about 1 deg per 10 ms at most)
    np.testing.assert_allclose(plan.theta[0], model.start)


def test_sphere_coupling_is_bounded_and_points_away(arm):
    robot, jm = arm
    theta = np.array([-0.1, 0.0, -0.2, 0.3])
    p = hand_position(robot, jm, theta)
    ob = SphereObstacle(robot, jm, p + np.array([0.0, 0.0, 0.05]), 0.03, influence_m=0.05, strength_m_per_s=1.0)
    C = ob(theta)
    assert 0 < np.linalg.norm(C) <= ob.bound_rad_per_s
    moved = hand_position(robot, jm, theta + 1e-3 * C)
    assert ob.clearance_m(theta + 1e-3 * C) > ob.clearance_m(theta)  # C moves the hand away
    assert np.linalg.norm(moved - p) > 0
    far = SphereObstacle(robot, jm, p + np.array([0.0, 0.0, 0.5]), 0.03, influence_m=0.05, strength_m_per_s=1.0)
    assert np.all(far(theta) == 0)


def test_hand_goal_on_a_multi_segment_movement_keeps_theta_and_theta_dot_continuous(arm):
    robot, jm = arm
    model = fit_model(load_recording(bundled("ADL007DR2angles.csv")))  # 4 segments: drink, back to rest
    target = hand_position(robot, jm, model.goal) + np.array([0.06, 0.04, 0.0])
    new, res = hand_goal_model(model, robot, jm, target)
    np.testing.assert_array_equal(new.goal, res.theta)  # the final posture is the IK's
    np.testing.assert_allclose(new.segments[-2].goal, model.segments[-2].goal)  # earlier sub-goals unchanged
    plan = replay(new, rate_hz=1000.0, duration_s=new.duration_s + 3.0)
    t_switch = new.segments[-1].t_start_s
    k = int(round(t_switch * 1000))
    window = slice(k - 3, k + 4)
    # around the final segment's switch theta and theta' change by no more than their neighbours do
    assert np.abs(np.diff(plan.theta[window], axis=0)).max() < 5e-3
    assert np.abs(np.diff(plan.theta_dot[window], axis=0)).max() < 0.05
    assert np.linalg.norm(hand_position(robot, jm, plan.theta[-1]) - target) < 2e-3  # 3 s on: the slow primitives
