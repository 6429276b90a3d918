"""The discrete step (proofs.step): ROS2's stability function is A-stable, exactly; the step graph's linearisation
at an equilibrium is R(hJ), exactly at rational points, and a step whose W drops the mu-coupling is caught."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import tfs.stepper
import tfs.stepper.scheme
from proofs import Verdict
from proofs.step import _step_jacobian, stability_function, stability_function_obligation, step_identity

R = sp.Rational
POINTS = [  # (w, tau, G, hold, h): signed weights, the counterexample's bank, steps of 100 Hz, 420 Hz, 5 ms
    ([R(5), R(-4)], [15, 150], 1, R(1, 10), R(1, 420)),
    ([R(1, 3), R(2, 3)], [15, 150], R(-1, 3), R(1, 2), R(1, 100)),
    ([R(7, 4), R(-3, 4)], [15, 2000], R(1, 1000), 0, R(1, 200)),
]


def test_ros2_is_a_stable_exactly():
    c = stability_function_obligation().check()
    assert c.verdict is Verdict.PROVED
    z = np.array([-1e-3, -1.0, -50.0, -1e4, -1 + 30j, -0.01 + 2j])
    g = tfs.stepper.GAMMA_ROS2
    assert np.all(np.abs(1 + 2 * z / (1 - g * z) + (z**2 / 2 - z) / (1 - g * z) ** 2) < 1)
    assert abs(complex(stability_function(sp.Float(0.1) * sp.I))) <= 1


@pytest.mark.parametrize("point", POINTS)
def test_step_linearisation_is_R_of_hJ(point):
    w, tau, G, hold, h = point
    assert step_identity(w, tau, G, hold, R(1, 200), R(1, 200), 4, 3, h)


def test_a_step_without_the_coupling_in_W_is_caught(monkeypatch):
    original = tfs.stepper.scheme.jacobian_parts

    def parts_without_coupling(n, feedback):
        syms, parts = original(n, feedback)

        def dropped(xs, vs):
            vd, A, B, u = parts(xs, vs)
            return vd, A, B, 0 * u

        return syms, dropped

    monkeypatch.setattr(tfs.stepper.scheme, "jacobian_parts", parts_without_coupling)
    tfs.stepper.ros2_step_function.cache_clear()
    _step_jacobian.cache_clear()
    try:
        w, tau, G, hold, h = POINTS[0]
        assert not step_identity(w, tau, G, hold, R(1, 200), R(1, 200), 4, 3, h)
    finally:
        tfs.stepper.ros2_step_function.cache_clear()
        _step_jacobian.cache_clear()
