"""Pinocchio RNEA vs Drake MultibodyPlant inverse dynamics on the same URDFs (an independent implementation)."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from hypothesis import example, given, strategies as st

from robots.drake_check import compare_inverse_dynamics, drake_available
from robots.models import available_robots, load_robot

pytestmark = pytest.mark.skipif(not drake_available(), reason="pydrake not importable (pip install drake)")
logging.getLogger("drake").setLevel(logging.ERROR)  # Talos: 'friction attribute not supported' (ID unaffected)

RTOL_TWO_CODES = 1e-12  # two implementations of the same recursion, double precision
_ROBOTS = {}


def _robot(name):
    if name not in _ROBOTS:
        _ROBOTS[name] = load_robot(name)
    return _ROBOTS[name]


@pytest.mark.parametrize("name", available_robots())
@given(seed=st.integers(0, 2**32 - 1))
@example(seed=0)
def test_inverse_dynamics_agree(name, seed):
    robot = _robot(name)
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.lower_limits, -np.pi)
    hi = np.minimum(robot.upper_limits, np.pi)
    q = rng.uniform(lo, hi)
    qd = rng.uniform(-3, 3, robot.nv)
    qdd = rng.uniform(-10, 10, robot.nv)
    c = compare_inverse_dynamics(robot, q, qd, qdd)
    assert c.max_abs_diff_nm <= RTOL_TWO_CODES * max(1.0, c.max_abs_tau_nm)


def test_gravity_matters_for_the_check():
    """Same URDF, Drake's default -Z gravity on the ISB human model would disagree: the check can fail."""
    robot = load_robot("human", gravity=(0.0, 0.0, -9.81))
    zero = np.zeros(robot.nv)
    c = compare_inverse_dynamics(robot, zero, zero, zero)
    assert c.max_abs_diff_nm < 1e-12
    ref = compare_inverse_dynamics(_robot("human"), zero, zero, zero)
    assert np.max(np.abs(c.tau_pinocchio - ref.tau_pinocchio)) > 1.0
