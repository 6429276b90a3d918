"""The Virtual Trainer of the demo report (tfs.app.report): the bundled patient scored against the bundled
therapist, and the corrected demonstration performed by the humanoid beside the patient's execution."""

import warnings

import numpy as np
import pytest

from robots.control import ControlSettings
from tfs.params import SERVO_GAINS
from tfs.app.report.virtual_trainer import SETTLE_S, run_trainer_demo


@pytest.fixture(scope="module")
def demo_and_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        demo = run_trainer_demo(control=ControlSettings(kp=SERVO_GAINS.kp_per_s2, kd=SERVO_GAINS.kd_per_s, substeps=8))
    return demo, caught


@pytest.fixture(scope="module")
def demo(demo_and_warnings):
    return demo_and_warnings[0]


def test_both_runs_stay_within_the_torque_limits(demo_and_warnings):
    from robots.control import TorqueSaturationWarning

    demo, caught = demo_and_warnings
    assert not [w for w in caught if issubclass(w.category, TorqueSaturationWarning)]
    assert demo.demo_run.saturation.summary() == demo.patient_run.saturation.summary() == "no saturation"


def test_the_patient_scores_below_the_reference_and_is_told_what_to_correct(demo):
    from tfs import trainer as T

    assert T.compare(demo.reference, demo.therapist).score == pytest.approx(100.0, abs=1e-6)
    assert 0.0 < demo.comparison.score < 90.0
    flexion = [d for d in demo.comparison.deviations if d.joint == "right_shoulder_flexion" and d.kind == "amplitude"]
    assert flexion and all("less than the reference" in d.text for d in flexion)


def test_the_corrected_demonstration_starts_where_the_patient_starts_and_moves_as_the_therapist(demo):
    arm = demo.demo_run.dofs
    patient, therapist = demo.patient.select(arm).angles_rad, demo.therapist.select(arm).angles_rad
    run = demo.demo_run
    np.testing.assert_allclose(run.q_real[0], patient[0], atol=1e-9)
    # the therapist's extension (shoulder flexion at its minimum), not the patient's half of it
    k = int(np.argmin(run.q_desired[:, 0]))
    assert np.rad2deg(abs(run.q_desired[k, 0] - therapist[:, 0].min())) < 3.0
    assert np.rad2deg(patient[:, 0].min() - run.q_desired[k, 0]) > 10.0
    # the humanoid performs it (computed torque at 420 Hz) within a degree, the patient's replay too
    assert np.rad2deg(np.abs(run.tracking_error).max()) < 1.0
    assert np.rad2deg(np.sqrt(np.mean(demo.patient_run.tracking_error ** 2))) < 1.0
    # the replay covers every recorded sample, then holds: control periods, not seconds
    periods = demo.patient_run.time_s.size
    assert periods == pytest.approx((demo.patient.duration_s + SETTLE_S) * demo.patient_run.rate_hz, abs=5)
    np.testing.assert_allclose(demo.patient_run.q_real[0], patient[0], atol=1e-9)


def test_postures_need_as_many_per_run(demo):
    from tfs.app.report.robot_figures import plot_postures

    q = demo.demo_run.q
    with pytest.raises(ValueError, match="every run must list 2 postures"):
        plot_postures(demo.robot, {"a": [(0.0, q[0]), (1.0, q[1])], "b": [(0.0, q[0])]}, "unused.png")
