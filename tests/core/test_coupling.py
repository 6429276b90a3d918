"""Coupling terms of eq. 1: the graph with C, its exact equivalence through the feedback input, joint obstacles."""

import casadi as ca
import numpy as np
import pytest

from tfs import PAPER, dynamics
from tfs.coupling import JointObstacle, coupled_replay
from tfs.model import MovementModel, Piece, Segment
from tfs.replay import Planner, ReplayError, replay


def _two_dof_reach():
    w = np.full(PAPER.n_primitives, 1 / PAPER.n_primitives)
    start, goal = np.zeros(2), np.array([1.0, 0.0])
    pieces = tuple((Piece(t_start_s=0.0, duration_s=3.0, goal=float(goal[d]), weights=w, params=PAPER),)
                   for d in range(2))
    return MovementModel(joint_names=("a", "b"), rate_hz=100.0, start=start, start_velocity=np.zeros(2),
                         segments=(Segment(t_start_s=0.0, duration_s=3.0, start=start, goal=goal, pieces=pieces),))


def test_coupled_graph_equals_the_feedback_graph_with_shifted_theta_R():
    n = 20
    coupled, fb = dynamics.coupled_dof_function(n), dynamics.dof_function(n, feedback=True)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, v, w = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        G, tr, C, mu = rng.normal(), rng.normal(), 3 * rng.normal(), rng.uniform(0.5, 5)
        a = coupled(x, v, w, G, tr, C, PAPER.tau, PAPER.gamma, PAPER.eps, PAPER.beta, mu)
        b = fb(x, v, w, G, float(dynamics.coupling_as_feedback(tr, C, mu)), PAPER.tau, PAPER.gamma, PAPER.eps,
               PAPER.beta, mu)
        for p, q in zip(a, b):
            np.testing.assert_allclose(np.asarray(p), np.asarray(q), rtol=1e-12, atol=1e-12)
    # the coupled graph with C = 0 is the paper's graph
    a = coupled(x, v, w, G, tr, 0.0, PAPER.tau, PAPER.gamma, PAPER.eps, PAPER.beta, mu)
    b = fb(x, v, w, G, tr, PAPER.tau, PAPER.gamma, PAPER.eps, PAPER.beta, mu)
    assert all(np.array_equal(np.asarray(p), np.asarray(q)) for p, q in zip(a, b))


def test_equivalence_is_symbolically_exact():
    sym = [ca.SX.sym(s) for s in ("x", "v", "G", "tr", "C", "mu")]
    x, v, G, tr, C, mu = sym
    f1 = dynamics.coupled_dof_function(1)(x, v, 1, G, tr, C, 15, 0.005, 0.005, 4, mu)[1]
    f2 = dynamics.dof_function(1)(x, v, 1, G, tr + C / mu, 15, 0.005, 0.005, 4, mu)[1]
    d = ca.Function("d", sym, [ca.simplify(f1 - f2)])
    assert float(d(0.3, -0.2, 0.7, 0.1, 2.0, 3.0)) == pytest.approx(0, abs=1e-14)


def test_coupling_needs_mu_and_finite_values():
    with pytest.raises(ValueError, match="mu > 0"):
        dynamics.coupling_as_feedback([0.0], [1.0], 0.0)
    with pytest.raises(ValueError, match="finite"):
        dynamics.coupling_as_feedback([0.0], [np.nan], 3.0)
    assert dynamics.coupling_as_feedback([0.5], [0.0], 0.0)[0] == 0.5


def test_zero_coupling_changes_nothing_and_a_constant_one_shifts_the_plan_by_C_over_beta():
    m = _two_dof_reach()
    free = replay(m, rate_hz=100.0)
    zero = coupled_replay(m, lambda th: np.zeros(2), rate_hz=100.0)
    np.testing.assert_array_equal(zero.theta, free.theta)
    p = Planner(m, rate_hz=100.0)
    C = np.array([0.0, 0.4])
    for _ in range(1000):  # 10 s: settled at the shifted equilibrium
        s = p.step(p.theta, coupling=C)  # a robot that tracks exactly
    assert s.theta[1] == pytest.approx(C[1] / PAPER.beta, abs=2e-3)


def test_joint_obstacle_is_avoided_and_the_goal_still_reached():
    m = _two_dof_reach()
    ob = JointObstacle(dofs=(0, 1), centre_rad=(0.5, -0.05), radius_rad=0.15, influence_rad=0.15,
                       strength_rad_per_s=4.0, n_dofs=2)
    free = replay(m, rate_hz=100.0, duration_s=6.0)
    plan = coupled_replay(m, ob, rate_hz=100.0, duration_s=6.0)
    assert ob.clearance_rad(free.theta).min() < -0.05          # the free plan goes through the ball
    assert ob.clearance_rad(plan.theta).min() > 0.0             # the coupled one passes around it
    assert np.all(np.abs(plan.theta[-1] - m.goal) < 0.01)       # and still ends at the goal
    assert np.linalg.norm(ob(np.array([0.5, 0.0]))) <= 4.0 + 1e-12
    assert np.all(ob(np.array([0.9, 0.5])) == 0)                 # outside the shell: no term


def test_bad_obstacles_are_refused():
    with pytest.raises(ReplayError, match="radius_rad"):
        JointObstacle(dofs=(0,), centre_rad=(0.0,), radius_rad=-1, influence_rad=0.1, strength_rad_per_s=1,
                      n_dofs=1)
    with pytest.raises(ReplayError, match="dofs"):
        JointObstacle(dofs=(3,), centre_rad=(0.0,), radius_rad=0.1, influence_rad=0.1, strength_rad_per_s=1,
                      n_dofs=2)


def test_planner_feeds_the_coupling_as_a_shifted_realised_angle_and_switches_on_the_real_one():
    rec_model = _two_dof_reach()
    a, b = Planner(rec_model, rate_hz=100.0), Planner(rec_model, rate_hz=100.0)
    C = np.array([0.3, -0.2])
    for k in range(50):
        tr = a.theta + 0.01 * np.sin(k)
        sa = a.step(tr, coupling=C)
        sb = b.step(tr + C / PAPER.mu)
        np.testing.assert_array_equal(sa.theta, sb.theta)
    with pytest.raises(ValueError, match="one value per DOF"):
        a.step(None, coupling=np.ones(3))


def test_triggered_policy_is_not_held_back_by_a_coupling(drinking_model):
    m = drinking_model
    free = replay(m, rate_hz=100.0, policy="triggered")
    p = Planner(m, rate_hz=100.0, policy="triggered")
    for _ in range(free.time_s.size - 1):
        p.step(p.theta, coupling=np.full(m.n_dofs, 0.06))  # C/mu = 0.02 rad, over the tolerance
    assert p.segment == len(m.segments) - 1  # every sub-goal was handed over as the unperturbed plan does


@pytest.fixture(scope="module")
def drinking_model():
    from tfs.datasets import bundled, load_recording
    from tfs.model import fit_model

    return fit_model(load_recording(bundled("ADL007DR2angles.csv")))
