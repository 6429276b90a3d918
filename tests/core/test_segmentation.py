"""Segmentation at zero-velocity points (paper §3.4) and per-DOF sub-goals, on bundled real recordings."""

import numpy as np
import pytest

from tfs.datasets import bundled, load_recording
from tfs.segmentation import DEFAULT_SEGMENTATION, SegmentationError, SegmentationSettings, joint_cuts, segment


def _rec(name="ADL007DR2angles.csv"):
    return load_recording(bundled(name))


def test_drinking_trial_splits_into_its_four_phases():
    rec = _rec()
    seg = segment(rec.angles_rad, rec.rate_hz)
    assert seg.n_segments == 4  # reach cup, cup to mouth, back to table, hand home (dataset README)
    assert seg.boundaries[0] == 0 and seg.boundaries[-1] == rec.n_samples - 1
    inner = seg.boundaries[1:-1]
    peak = seg.speed.max()
    assert np.all(seg.speed[inner] < DEFAULT_SEGMENTATION.speed_threshold_rel * peak)
    assert np.all(np.diff(seg.boundaries) >= DEFAULT_SEGMENTATION.min_segment_s * rec.rate_hz - 1e-9)


def test_single_reach_is_one_segment():
    rec = _rec("ADL007FR1angles.csv")
    assert segment(rec.angles_rad, rec.rate_hz).n_segments == 1


def test_dof_boundaries_contain_segment_boundaries_and_pieces_are_near_monotonic():
    rec = _rec()
    seg = segment(rec.angles_rad, rec.rate_hz)
    for d, b in enumerate(seg.dof_boundaries):
        assert set(seg.boundaries.tolist()) <= set(b.tolist())
        q = rec.angles_rad[:, d]
        rom = np.ptp(q)
        for k0, k1 in zip(b[:-1], b[1:]):
            piece = q[k0:k1 + 1]
            net = abs(piece[-1] - piece[0])
            # excursion beyond the straight span is small: close to monotonic
            assert np.ptp(piece) - net <= max(0.05 * rom, 3 * DEFAULT_SEGMENTATION.dof_prominence_abs_rad)


def test_per_dof_option_has_no_common_cuts():
    rec = _rec()
    seg = segment(rec.angles_rad, rec.rate_hz, SegmentationSettings(per_dof=True))
    assert seg.n_segments == 1
    assert all(b.size > 2 for b in seg.dof_boundaries)


def test_no_motion_gives_one_segment():
    Q = np.full((100, 4), 0.3)
    seg = segment(Q, 100.0)
    assert seg.n_segments == 1
    assert all(b.tolist() == [0, 99] for b in seg.dof_boundaries)


def test_joint_cuts_on_synthetic_two_reaches():
    t = np.arange(0, 4, 0.01)
    v = np.sin(np.pi * t / 2) ** 2 * np.sign(np.sin(np.pi * t / 2))  # speed zero at t = 2
    cuts = joint_cuts(np.c_[np.abs(v)], 100.0)
    assert cuts.tolist()[0] == 0 and cuts[-1] == t.size - 1
    assert any(abs(c - 200) <= 2 for c in cuts)


@pytest.mark.parametrize("field,value", [("speed_threshold_rel", -0.1), ("min_segment_s", 0.0),
                                         ("speed_threshold_rel", 2.0), ("per_dof", "yes"),
                                         ("min_piece_s", float("nan"))])
def test_settings_are_validated(field, value):
    with pytest.raises(SegmentationError, match=field):
        SegmentationSettings(**{field: value})


def test_settings_round_trip():
    s = SegmentationSettings(per_dof=True, min_segment_s=0.5)
    assert SegmentationSettings.from_dict(s.to_dict()) == s
    with pytest.raises(SegmentationError, match="unknown"):
        SegmentationSettings.from_dict({"bogus": 1})
