"""Pinocchio RNEA vs Drake MultibodyPlant inverse dynamics on the same URDFs (an independent implementation)."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from hypothesis import example, given, strategies as st
from hypothesis.extra.numpy import arrays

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


MAX_DOFS = 64  # more than any bundled robot (romeo: 55); each robot reads the first nq / nv entries


@pytest.mark.parametrize("name", available_robots())
@given(u=arrays(np.float64, MAX_DOFS, elements=st.floats(0.0, 1.0)),
       qd=arrays(np.float64, MAX_DOFS, elements=st.floats(-3.0, 3.0)),
       qdd=arrays(np.float64, MAX_DOFS, elements=st.floats(-10.0, 10.0)))
@example(u=np.full(MAX_DOFS, 0.5), qd=np.ones(MAX_DOFS), qdd=-np.ones(MAX_DOFS))
def test_inverse_dynamics_agree(name, u, qd, qdd):
    """At a configuration inside the joint limits (u in [0, 1] between them) and any velocity, acceleration."""
    robot = _robot(name)
    lo = np.maximum(robot.lower_limits, -np.pi)
    hi = np.minimum(robot.upper_limits, np.pi)
    assert lo.size <= MAX_DOFS and robot.nv <= MAX_DOFS
    q = lo + u[:lo.size] * (hi - lo)
    qd, qdd = qd[:robot.nv], qdd[:robot.nv]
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
