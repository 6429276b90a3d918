"""The campaign's push distributions: seeded per run, inside their documented ranges."""

from __future__ import annotations

import numpy as np

from robots.campaign import DEFAULT_DISTRIBUTION, campaign_duration_s, draw_push, push_from_dict, push_to_dict


def test_each_run_has_its_own_reproducible_push_inside_the_distributions():
    d = DEFAULT_DISTRIBUTION
    pushes = [draw_push(3, i, side="left", movement_s=2.0) for i in range(300)]
    assert push_to_dict(draw_push(3, 17, side="left", movement_s=2.0)) == push_to_dict(pushes[17])
    assert push_to_dict(draw_push(4, 17, side="left", movement_s=2.0)) != push_to_dict(pushes[17])
    mags = np.array([np.linalg.norm(p.force_n) for p in pushes])
    assert d.magnitude_n[0] <= mags.min() and mags.max() <= d.magnitude_n[1]
    lengths = np.array([p.t_end_s - p.t_start_s for p in pushes])
    assert d.duration_s[0] <= lengths.min() and lengths.max() <= d.duration_s[1]
    onsets = np.array([p.t_start_s for p in pushes])
    assert 0.0 <= onsets.min() and onsets.max() <= 2.0
    assert {p.frame for p in pushes} == {f"left_{f}" for f in d.frames}
    directions = np.array([p.force_n for p in pushes]) / mags[:, None]
    assert np.all(np.abs(directions.mean(axis=0)) < 0.15)  # uniform on the sphere: mean near 0 (n = 300)
    assert all(p.t_end_s + 1.0 <= campaign_duration_s(2.0, 1.0) for p in pushes)
    p = pushes[5]
    assert push_to_dict(push_from_dict(push_to_dict(p))) == push_to_dict(p)
