"""``tfs fit --online``: a recording replayed through the streaming learner, its error over time."""

from pathlib import Path

import pytest

from tfs.app.main import main
from tfs.model import load_model

DATA = Path(__file__).resolve().parents[2] / "tfs" / "data"


def test_fit_online_prints_the_table_and_writes_its_files(tmp_path, capsys):
    out, csv, png = tmp_path / "m.json", tmp_path / "e.csv", tmp_path / "e.png"
    code = main(["fit", "--online", str(DATA / "ADL007DR2angles.csv"), "--every", "1", "-o", str(out),
                 "--csv", str(csv), "--plot", str(png)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "learning RMS [deg]" in text and "final model: 4 segments (batch fit: 4)" in text
    rows = csv.read_text().splitlines()
    assert rows[0] == "t_s,segments_closed,learning_rms_deg,learning_rel_pct,closed_rmse_deg"
    assert len(rows) == 1 + 6 and rows[-1].startswith("5.59,4,")
    assert load_model(out).provenance["online"]["forgetting"] == 1.0
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, match", [
    (["--forgetting", "0.9", "-o", "m.json"], "--forgetting needs --online"),
    (["--online", "--forgetting", "1.5"], "lambda must be in (0, 1]"),
    (["--online", "--proved-pieces"], "--online does not take --proved-pieces"),
])
def test_bad_online_options_are_usage_errors(argv, match, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["fit", str(DATA / "ADL007DR2angles.csv"), *argv])
    err = capsys.readouterr().err
    assert code == 2 and match in err and "Traceback" not in err
