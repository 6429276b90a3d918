"""``tfs verify`` and the top-level API."""

from __future__ import annotations

import json
import math

import pytest

import proofs
from tfs.app.main import main
from tfs.params import PAPER, TFSParams


def test_verify_paper_all_ok():
    certs = proofs.verify(PAPER)
    assert all(c.ok for c in certs), [(c.obligation_id, c.verdict) for c in certs if not c.ok]
    ids = {c.obligation_id for c in certs}
    assert {"T0.eq6_literal", "T1.primitive_all_G_tau_interval", "T2.signed_weights_mixture_stable"} <= ids
    table = proofs.report_table(certs)
    assert "| T0.eq6_literal | REFUTED | REFUTED | yes |" in table


def test_cli_json_exit_zero(capsys):
    assert main(["verify", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert all(d["ok"] for d in data)


def test_cli_params_outside_range(tmp_path, capsys):
    p = tmp_path / "p.json"
    p.write_text(json.dumps(TFSParams(tau_max=2500.0).to_dict()))
    assert main(["verify", "--params", str(p), "--json"]) == 0
    data = {d["obligation_id"]: d for d in json.loads(capsys.readouterr().out)}
    assert data["T1.primitive_all_G_tau_interval"]["verdict"] == "OPEN"
    assert data["T0.strict_lyapunov"]["verdict"] == "PROVED"


@pytest.mark.slow
def test_cli_verifies_a_fitted_model(tmp_path, capsys):
    """Every piece of a default fit gets a verdict per case; a blocked-robot refutation names its hold; the exit
    status says whether all were proved."""
    from tfs.datasets import bundled, load_recording
    from tfs.model import fit_model, save_model

    path = save_model(fit_model(load_recording(bundled())), tmp_path / "m.json")
    rc = main(["verify", str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    pieces = [c for c in out["pieces"] if c["obligation_id"].startswith("piece[")]
    cases = {c["obligation_id"].rsplit(".", 1)[1] for c in pieces}
    assert cases == {"blocked", "step", "servo", "computed_torque", "unperturbed"}
    assert len(pieces) > 40
    assert not any(c["verdict"] == "NUMERICALLY_SUPPORTED" for c in pieces)
    for c in pieces:
        if c["verdict"] == "REFUTED" and c["obligation_id"].endswith(".blocked"):
            assert math.isfinite(c["witness"]["hold_rad"])
    assert rc == (0 if all(c["verdict"] == "PROVED" for c in out["pieces"]) else 1)
    cover = {r["certificate"]: r for r in out["paper_certificate_coverage"]}
    assert cover["T1.pd_servo_feedback"]["covers"] == 0  # Kp = 400, one primitive: it covers no fitted piece
    assert main(["verify", str(path)]) == rc
    text = capsys.readouterr().out
    assert "| T1." not in text and "covers the pd_servo case of 0 of" in text  # no paper row printed as a verdict


def test_cli_verifies_a_proved_fit(tmp_path, capsys):
    """A fit with proved_pieces=True keeps only pieces the exact check proves: tfs verify proves every one."""
    from tfs.datasets import bundled, load_recording
    from tfs.model import FitSettings, fit_model, save_model
    from tfs.recording import Recording

    rec = load_recording(bundled())
    short = Recording.from_array(rec.angles_rad[:200], joint_names=rec.joint_names, rate_hz=rec.rate_hz,
                                 source="first 2 s")
    path = save_model(fit_model(short, settings=FitSettings(proved_pieces=True)), tmp_path / "m.json")
    assert main(["verify", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pieces"] and all(c["verdict"] == "PROVED" for c in out["pieces"])


def test_cli_model_that_cannot_be_read_is_an_error(tmp_path, capsys):
    bad = tmp_path / "m.json"
    bad.write_text('{"format": "something else"}')
    assert main(["verify", str(bad)]) == 1
    assert "m.json" in capsys.readouterr().err


def test_fit_can_be_told_to_keep_unstable_weights_and_verify_flags_them(tmp_path):
    """Without the stability safeguard, real fits produce pieces whose blocked-robot equilibrium is unstable."""
    from proofs.tier2 import verify_model
    from tfs.datasets import bundled, load_recording
    from tfs.model import FitSettings, fit_model

    from tfs.recording import Recording

    rec = load_recording(bundled())
    short = Recording.from_array(rec.angles_rad[:200], joint_names=rec.joint_names, rate_hz=rec.rate_hz,
                                 source="first 2 s")
    raw = fit_model(short, settings=FitSettings(stable_weights=False, max_weight_l1=1e12))
    safe = fit_model(short, settings=FitSettings(proved_pieces=True))
    assert any(not c.ok for c in verify_model(raw))
    assert all(c.ok for c in verify_model(safe))


def test_fit_proved_pieces_from_the_command_line_verifies(tmp_path, capsys):
    """tfs fit --proved-pieces writes a model whose every piece tfs verify proves (exit 0)."""
    from tfs.datasets import bundled, load_recording
    from tfs.io_csv import write_csv
    from tfs.recording import Recording

    rec = load_recording(bundled())
    csv = tmp_path / "short.csv"
    write_csv(csv, Recording.from_array(rec.angles_rad[:200], joint_names=rec.joint_names, rate_hz=rec.rate_hz,
                                        source="first 2 s"))
    model = tmp_path / "m.json"
    assert main(["fit", str(csv), "-o", str(model), "--proved-pieces"]) == 0
    capsys.readouterr()
    assert main(["verify", str(model), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pieces"] and all(c["verdict"] == "PROVED" for c in out["pieces"])
