"""``tfs fit``, ``tfs rollout``, ``tfs info`` and Figure 5, end to end on bundled real recordings."""

import json

import numpy as np
import pytest
from tests.support import assert_plot_drawn

from tfs.app.main import main
from tfs.datasets import bundled, load_recording
from tfs.io_csv import read_csv, write_csv
from tfs.model import MODEL_VERSION, load_model
from tfs.replay import relative_rmse


@pytest.fixture
def fitted(tmp_path):
    out = tmp_path / "drink.json"
    assert main(["fit", str(bundled("ADL007DR2angles.csv")), "-o", str(out)]) == 0
    return out


def test_fit_writes_a_valid_model_with_provenance(fitted):
    m = load_model(fitted)
    data = json.loads(fitted.read_text())
    assert data["format"] == "tfs-movement-model"
    assert data["provenance"]["source"].endswith("ADL007DR2angles.csv")
    assert data["provenance"]["sha256"] == load_recording(bundled("ADL007DR2angles.csv")).sha256()
    assert len(m.segments) == 4


def test_fit_reports_and_records_every_blocked_robot_verdict(capsys, fitted):
    from proofs.pieces import decide_blocked, model_piece_systems

    out = fitted  # capsys is set up first: it holds what the fit printed
    text = capsys.readouterr().out
    rec = json.loads(out.read_text())["provenance"]["blocked_robot"]
    m = load_model(out)
    want = {"PROVED": 0, "REFUTED": 0, "OPEN": 0}
    refuted = []
    for k, name, j, sys_ in model_piece_systems(m):
        v, _, wit = decide_blocked(sys_, prove=False)
        assert v.value != "PROVED"  # the fit screens; tfs verify proves
        want[v.value] += 1
        if v.value == "REFUTED":
            refuted.append((k, name, j))
    assert rec["counts"] == want and sum(want.values()) == sum(len(d) for s in m.segments for d in s.pieces)
    assert [(r["segment"], r["dof"], r["piece"]) for r in rec["refuted"]] == refuted
    assert all(np.isfinite(r["hold_rad"]) for r in rec["refuted"])
    assert f"{want['REFUTED']} of " in text and "pieces REFUTED" in text
    for r in rec["refuted"][:10]:
        assert f"REFUTED: segment {r['segment']}, {r['dof']}, piece {r['piece']}, breaking hold" in text


def test_rollout_reads_back_and_matches_the_recording(fitted, tmp_path):
    out = tmp_path / "plan.csv"
    assert main(["rollout", str(fitted), "-o", str(out)]) == 0
    plan = read_csv(out)
    rec = load_recording(bundled("ADL007DR2angles.csv"))
    assert plan.joint_names == rec.joint_names
    assert np.all(relative_rmse(rec.angles_rad, plan.angles_rad) < 0.005)


def test_rollout_with_goal_time_scale_rate_and_policy(fitted, tmp_path):
    out = tmp_path / "mod.csv"
    args = ["rollout", str(fitted), "-o", str(out), "--goal", "right_elbow_flexion=1.2", "--time-scale", "1.5",
            "--rate", "200", "--policy", "timed"]
    assert main(args) == 0
    plan = read_csv(out)
    m = load_model(fitted)
    assert plan.rate_hz == pytest.approx(200.0)
    assert plan.time_s[-1] == pytest.approx(1.5 * m.duration_s, abs=0.01)
    assert abs(plan.column("right_elbow_flexion")[-1] - 1.2) < 0.05
    trig = tmp_path / "trig.csv"
    assert main(["rollout", str(fitted), "-o", str(trig), "--policy", "triggered"]) == 0
    assert np.all(np.abs(read_csv(trig).angles_rad[-1] - m.goal) < 0.011)


def test_fit_csv_with_joints_unit_and_rate(tmp_path):
    rec = load_recording(bundled("ADL007FR1angles.csv"))
    csv = tmp_path / "rec.csv"
    cols = {n: np.rad2deg(rec.angles_rad[:, i]) for i, n in enumerate(rec.joint_names)}
    write_csv(csv, cols, time_s=rec.time_s - rec.time_s[0])
    out = tmp_path / "m.json"
    assert main(["fit", str(csv), "-o", str(out), "--format", "csv", "--unit", "deg",
                 "--joints", "right_elbow_flexion,right_shoulder_flexion", "--rate", "100"]) == 0
    m = load_model(out)
    assert m.joint_names == ("right_elbow_flexion", "right_shoulder_flexion")


def test_info_prints_summary(fitted, capsys):
    assert main(["info", str(fitted)]) == 0
    text = capsys.readouterr().out
    assert f"tfs-movement-model v{MODEL_VERSION}" in text and "segment 3" in text and "sha256" in text


def test_errors_are_reported_not_raised(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "tfs-movement-model", "version": 7}')
    assert main(["info", str(bad)]) == 1
    assert "unknown model version" in capsys.readouterr().err
    assert main(["rollout", str(bad), "-o", str(tmp_path / "x.csv")]) == 1
    assert main(["fit", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "m.json")]) == 1


def test_rollout_refuses_bad_goal_syntax(fitted, tmp_path, capsys):
    assert main(["rollout", str(fitted), "-o", str(tmp_path / "x.csv"), "--goal", "right_elbow_flexion"]) == 2
    assert "NAME=RAD" in capsys.readouterr().err
    assert main(["rollout", str(fitted), "-o", str(tmp_path / "x.csv"), "--goal", "nose=1"]) == 2


def test_figure5_from_a_real_drinking_trial(tmp_path):
    from tfs.app.report.model_figures import figure5

    fig = figure5(tmp_path / "fig5.png")
    assert fig.path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert_plot_drawn(fig.path)
    assert len(fig.model.segments) == 4
    assert np.all(fig.relative_rmse < 0.005)


def test_fit_that_fails_its_check_exits_1_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from dataclasses import replace

    import tfs.model as M

    monkeypatch.setitem(M.fit_model.__kwdefaults__, "settings", replace(M.DEFAULT_FIT, max_error_rel=1e-7))
    out = tmp_path / "m.json"
    with pytest.warns(M.FitWarning):
        assert main(["fit", str(bundled("ADL007DR2angles.csv")), "-o", str(out), "--force"]) == 0
    assert out.exists()
    out.unlink()
    assert main(["fit", str(bundled("ADL007DR2angles.csv")), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert not out.exists()
    assert "right_shoulder_flexion: RMSE" in err and "segment" in err and "--force" in err
