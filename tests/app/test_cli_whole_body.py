"""``tfs fit --joints all`` and ``tfs simulate`` of a whole-body model; unmapped joints refused by name."""

import json

import pytest

from robots.joint_map import JOINT_MAP_DIR
from tfs.app.main import main
from tfs.datasets import bundled
from tfs.io_csv import read_table
from tfs.model import load_model

M07 = bundled("m07_s01_e01_angles.txt.gz")


@pytest.fixture(scope="module")
def whole_body_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("wb") / "m07_all.json"
    assert main(["fit", str(M07), "--joints", "all", "-o", str(out)]) == 0
    return out


def test_fit_joints_all_keeps_every_mapped_column(whole_body_model, capsys):
    mapped = list(json.loads((JOINT_MAP_DIR / "human" / "ui_prmd_vicon.json").read_text())["dofs"])
    names = load_model(whole_body_model).joint_names
    assert sorted(names) == sorted(mapped) and len(names) > 8


def test_simulate_drives_every_mapped_joint(whole_body_model, tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", str(whole_body_model), "-o", str(out), "--substeps", "1", "--settle", "0"]) == 0
    header = read_table(out).header
    for name in load_model(whole_body_model).joint_names:
        assert f"{name}.real" in header and f"{name}.torque" in header


def test_simulate_names_the_unmapped_joints_before_running(tmp_path, capsys):
    model = tmp_path / "head.json"
    assert main(["fit", str(M07), "--joints", "right_shoulder.X,head.Y", "-o", str(model)]) == 0
    capsys.readouterr()
    out = tmp_path / "run.csv"
    assert main(["simulate", str(model), "-o", str(out)]) != 0
    err = capsys.readouterr().err
    assert "head.Y" in err and "no map on robot 'human'" in err and "[simulate]" not in err
    assert not out.exists()
