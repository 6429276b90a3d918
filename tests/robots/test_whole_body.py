"""A whole-body run (every mapped UI-PRMD Vicon column driven by its TFS) starts the robot on the plan's state:
the episodes start mid-movement, and a robot started at rest lags the plan from the first period."""

import warnings

import numpy as np
import pytest

from robots.joint_map import mapped_dofs
from robots.models import load_robot
from robots.whole_body import perform_whole_body
from tfs.datasets import UI_PRMD_VICON_JOINTS, bundled, load_ui_prmd
from tfs.model import fit_model

ALL_COLUMNS = tuple(f"{j}.{a}" for j in UI_PRMD_VICON_JOINTS for a in ("Y", "X", "Z"))


@pytest.fixture(scope="module")
def runs():
    human = load_robot("human")
    model = fit_model(load_ui_prmd(bundled("m08_s01_e01_angles.txt.gz"), joints=mapped_dofs(human, ALL_COLUMNS)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        moving = perform_whole_body(model, human, settle_s=0.2)
        rest = perform_whole_body(model, human, settle_s=0.2, start_at_rest=True)
    return model, moving, rest


def test_the_robot_starts_with_the_plans_velocity(runs):
    model, moving, rest = runs
    assert np.max(np.abs(model.start_velocity)) > 0.5  # the episode starts mid-movement [rad/s]
    assert np.allclose(moving.result.qd_real[0], model.start_velocity, atol=1e-12)
    assert np.allclose(moving.result.q_real[0], model.start, atol=1e-12)
    assert np.allclose(rest.result.qd_real[0], 0.0)


def test_started_on_the_plan_the_whole_body_tracks_within_a_tenth_of_a_degree(runs):
    model, moving, rest = runs
    assert len(moving.result.dofs) == 22
    assert moving.non_finite == 0
    assert moving.tracking_rms_deg.max() <= 0.1
    assert not moving.result.saturation.any_saturated
    assert moving.peak_torque_over_limit < 1.0
    assert moving.peak_torque_joint in load_robot("human").joint_names
    # started at rest, the robot lags the plan more in the first 50 ms, and over the run
    first = slice(0, 21)
    lag = lambda run: np.abs(run.result.tracking_error[first]).max()  # noqa: E731
    assert lag(rest) > 2 * lag(moving)
    assert rest.tracking_rms_deg.max() > moving.tracking_rms_deg.max()
