"""Figures 1-3 of the paper, reproduced: the numbers behind each plot are checked, and the PNGs are drawn."""

import numpy as np
import pytest
from tests.support import assert_plot_drawn

from tfs.datasets import bundled, load_recording
from tfs.figures import (figure1_data, figure2_data, figure3_data, plot_figure1, plot_figure2, plot_figure3)

FIG2_RECORDING = "ADL007FR1angles.csv"  # UE-ADL reach forward, right arm (bundled, MIT licence)


def test_figure1_bell_shaped_velocities_peak_later_as_tau_falls(tmp_path):
    f = figure1_data()
    peaks = f.peak_time_s
    assert np.all(np.diff(peaks) < 0)  # tau increases with i, so peaks come earlier
    np.testing.assert_allclose(peaks[[0, -1]], [1.43, 0.11], atol=0.01)  # DESIGN.md §1
    np.testing.assert_allclose(f.v.max(axis=0)[[0, -1]], [1.5, 3.2], atol=0.02)
    for i in range(f.v.shape[1]):  # one hump: rises to the peak, then falls
        k = np.argmax(f.v[:, i])
        assert np.all(np.diff(f.v[: k + 1, i]) >= -1e-12)
        assert np.all(np.diff(f.v[k:, i]) <= 1e-3)
    assert np.max(f.x) < 1 + 4e-4 and np.all(np.abs(f.x[-1] - 1) < 1e-3)
    assert_plot_drawn(plot_figure1(f, tmp_path / "fig1.png"))


def test_figure2_fits_a_real_elbow_reach(tmp_path):
    rec = load_recording(bundled(FIG2_RECORDING))
    elbow = rec.angles_rad[:, rec.joint_names.index("right_elbow_flexion")]
    assert np.ptp(elbow) > np.deg2rad(30)  # a real reach, not a still arm
    f = figure2_data(elbow, rate_hz=rec.rate_hz, label="right elbow, UE-ADL reach forward")
    assert f.relative_rmse <= 0.005
    assert abs(f.primitive.weights.sum() - 1) < 1e-12
    assert_plot_drawn(plot_figure2(f, tmp_path / "fig2.png"))


def test_figure3_plan_slows_then_returns_and_reaches_goal(tmp_path):
    f = figure3_data()
    t = f.perturbed.time_s
    p, u = f.perturbed.theta[:, 0], f.unperturbed.theta[:, 0]
    pd, ud = f.perturbed.theta_dot[:, 0], f.unperturbed.theta_dot[:, 0]
    inside = (t > 0.52) & (t < 0.7)
    assert np.all(pd[inside] < 0.3 * ud[inside])  # the plan slows while the robot is held
    assert p[np.searchsorted(t, 0.7)] < u[np.searchsorted(t, 0.7)] - 0.05
    late = t > 2.5
    assert np.max(np.abs(p[late] - u[late])) < 1e-3  # back on the unperturbed trajectory
    assert abs(p[-1] - f.goal_rad) < 1e-3
    np.testing.assert_array_equal(p[t <= 0.5], u[t <= 0.5])  # identical before the perturbation
    assert_plot_drawn(plot_figure3(f, tmp_path / "fig3.png"))


@pytest.mark.parametrize("G", [-1.0, 0.3])
def test_figure3_with_other_goals(G):
    f = figure3_data(G=G)
    assert abs(f.perturbed.theta[-1, 0] - G) < 1e-3 * max(1, abs(G))
