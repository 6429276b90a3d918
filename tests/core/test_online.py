"""Streaming learning (tfs.online): the causal velocity and cuts against the batch ones, the learner against the
batch fit at lambda = 1, and what forgetting and the provisional goal change."""

from dataclasses import replace

import numpy as np
import pytest

from tfs.datasets import bundled, load_recording
from tfs.learning import savgol_velocity
from tfs.model import DEFAULT_FIT, fit_model
from tfs.online import LaggedVelocity, OnlineCuts, OnlineError, OnlineLearner, batch_equivalent, learn_online
from tfs.recording import Recording
from tfs.segmentation import DEFAULT_SEGMENTATION, joint_cuts

#: The settings of the equality test: the ranges of motion so far (online) and of the whole recording (batch)
#: do not enter the pieces' eps nor the refinement tolerance (tfs.online.batch_equivalent).
NO_ROM = replace(DEFAULT_FIT, scale_floor_rom_rel=0.0, refine_tolerance_rel=0.0)


@pytest.fixture(scope="module")
def rec():
    """The bundled drinking trial, its first 3.6 s: two zero-velocity cuts."""
    full = load_recording(bundled("ADL007DR2angles.csv"))
    return Recording(time_s=full.time_s[:360], angles_rad=full.angles_rad[:360], joint_names=full.joint_names,
                     source="ADL007DR2angles.csv[:360]")


def _stream(rec, **kw):
    learner = OnlineLearner(rec.joint_names, rec.rate_hz, **kw)
    for q in rec.angles_rad:
        learner.push(q)
    return learner, learner.finish(force=True)


def _weights(model):
    return [(p.t_start_s, p.goal, p.weights) for s in model.segments for dof in s.pieces for p in dof]


def test_lagged_velocity_is_the_batch_savgol(rec):
    Q = rec.angles_rad
    lv = LaggedVelocity(Q.shape[1], rec.rate_hz, DEFAULT_SEGMENTATION.velocity_window_s)
    got = [v for q in Q for v in lv.push(q)] + list(lv.finish())
    np.testing.assert_allclose(np.array(got), savgol_velocity(Q, rec.rate_hz), rtol=0, atol=1e-11)


def test_online_cuts_are_the_batch_cuts_when_the_peak_comes_first(rec):
    Qd = savgol_velocity(rec.angles_rad, rec.rate_hz)
    cuts = OnlineCuts(rec.rate_hz, DEFAULT_SEGMENTATION)
    for s in np.linalg.norm(Qd, axis=1):
        cuts.push(s)
    batch = joint_cuts(Qd, rec.rate_hz)
    assert batch.size >= 3
    assert cuts.cuts == batch[:-1].tolist()


def test_a_cut_before_a_faster_movement_is_missed_online():
    """The batch threshold is a fraction of the whole recording's peak speed, the online one of the peak so far."""
    t = np.arange(300) / 100.0
    # a slow bump (peak 0.1 rad/s), a minimum of 0.05 rad/s at 1 s, then a fast bump (peak 1.05 rad/s)
    speed = 0.05 + np.abs(np.sin(np.pi * t)) * np.where(t < 1.0, 0.05, 1.0)
    cuts = OnlineCuts(100.0, DEFAULT_SEGMENTATION)
    for s in speed:
        cuts.push(s)
    assert 100 in joint_cuts(speed[:, None], 100.0).tolist()
    assert 100 not in cuts.cuts


def test_lambda_one_equals_the_batch_fit(rec):
    learner, online = _stream(rec, settings=NO_ROM)
    batch = fit_model(rec, settings=batch_equivalent(NO_ROM), force=True)
    assert [g.t_start_s for g in online.segments] == pytest.approx([g.t_start_s for g in batch.segments])
    a, b = _weights(online), _weights(batch)
    assert len(a) == len(b) > len(online.segments) * online.n_dofs  # the DOFs' own sub-goals as in the batch fit
    for (t_a, g_a, w_a), (t_b, g_b, w_b) in zip(a, b):
        assert t_a == pytest.approx(t_b) and g_a == g_b
        np.testing.assert_allclose(w_a, w_b, rtol=0, atol=1e-7 * max(1.0, np.abs(w_b).sum()))
    # forgetting changes the weights: the comparison above can tell them apart
    _, forgetful = _stream(rec, settings=NO_ROM, forgetting=0.95)
    assert max(np.abs(x[2] - y[2]).max() for x, y in zip(_weights(forgetful), b)) > 1e-3


@pytest.mark.filterwarnings("ignore:stream. the online model does not reproduce")
def test_provisional_goal_costs_accuracy(rec):
    """Keeping the weights learned at the provisional goal, replayed at the true goal, misses the recording by far
    more than the re-based segments (the consequence measured by bench/online.py)."""
    based, _ = _stream(rec)
    kept, _ = _stream(rec, rebase=False)
    err = lambda lr: np.sqrt(np.mean((lr.plan() - rec.angles_rad) ** 2))  # noqa: E731
    assert err(kept) > 10 * err(based)
    assert len(based.errors_rad) == rec.angles_rad.shape[0]  # the error while learning, every sample


def test_learn_online_times_and_tabulates(rec):
    run = learn_online(rec, every_s=1.0, force=True)
    assert [r.t_s for r in run.timeline][:3] == pytest.approx([0.99, 1.99, 2.99])
    assert run.timeline[-1].segments_closed == len(run.model.segments)
    assert run.push_s.shape == (rec.angles_rad.shape[0],) and run.cost_per_sample_us > 0


@pytest.mark.parametrize("kw, match", [({"forgetting": 1.5}, "forgetting"), ({"forgetting": 0.0}, "forgetting"),
                                       ({"rate_hz": 0.01}, "rate_hz"),
                                       ({"settings": replace(DEFAULT_FIT, proved_pieces=True)}, "proved_pieces")])
def test_bad_settings_are_refused(kw, match):
    args = {"rate_hz": 100.0, **kw}
    with pytest.raises(OnlineError, match=match):
        OnlineLearner(["a"], **args)


def test_bad_samples_are_refused(rec):
    learner = OnlineLearner(rec.joint_names, rec.rate_hz)
    with pytest.raises(OnlineError, match="expected 4 finite angles"):
        learner.push([0.0, np.nan, 0.0, 0.0])
    with pytest.raises(OnlineError, match="fewer than the differentiator"):
        learner.finish()
