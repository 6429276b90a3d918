"""``tfs view``: a run or a model in 3D as an offline page; bad input refused with a clear message; the report's
3D views, and what the report says when they cannot be drawn."""

import numpy as np
import pytest

from tfs.app.main import main
from tfs.io_csv import write_csv

pytest.importorskip("meshcat", reason='the 3D view needs meshcat-python: pip install "tfs-imitation[view]"')

RATE_HZ = 420.0


@pytest.fixture(scope="module")
def run_csv(tmp_path_factory):
    """A RUN.csv as ``tfs simulate`` writes it (time, NAME.desired, NAME.real, NAME.torque), 1.5 s."""
    t = np.arange(int(1.5 * RATE_HZ)) / RATE_HZ
    cols = {}
    for k, dof in enumerate(("right_shoulder_flexion", "right_shoulder_abduction", "right_shoulder_rotation",
                             "right_elbow_flexion")):
        angle = 0.5 * (k + 1) * t / t[-1]
        cols[f"{dof}.desired"], cols[f"{dof}.real"], cols[f"{dof}.torque"] = angle, 0.9 * angle, 0 * t
    return write_csv(tmp_path_factory.mktemp("run") / "run.csv", cols, time_s=t)


def test_view_writes_an_offline_page_of_the_run_with_its_push(run_csv, tmp_path, capsys):
    out = tmp_path / "run.html"
    assert main(["view", str(run_csv), "-o", str(out), "--push", "right_hand:80:-y:0.5-1.0"]) == 0
    page = out.read_text()
    assert "tfs3d-js" in page and "push: 80 N on right_hand" in page and "/push0" in page
    assert "38 frames at 25 frames/s" in capsys.readouterr().out  # 1.5 s at 25 frames/s, both ends


def test_view_of_a_model_plays_its_plan(tmp_path):
    from tfs.datasets import bundled, load_recording
    from tfs.model import fit_model, save_model

    rec = load_recording(bundled("ADL007FR1angles.csv"))
    model = save_model(fit_model(rec.select(["right_elbow_flexion"])), tmp_path / "m.json")
    out = tmp_path / "m.html"
    assert main(["view", str(model), "-o", str(out)]) == 0 and "set_animation" in out.read_text()


def _csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")
    return path


@pytest.mark.parametrize("header, message", [
    (["time", "a.real", "b.real"], "name DOFs robot 'human' does not map"),
    (["time", "x", "y"], "no NAME.real columns"),
    (["right_elbow_flexion.real"], "no time column"),
])
def test_a_run_without_the_columns_of_the_robot_is_refused(tmp_path, capsys, header, message):
    bad = _csv(tmp_path / "bad.csv", header, [[0.0] * len(header), [0.01] * len(header)])
    assert main(["view", str(bad), "-o", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tfs view: error:") and message in err and str(bad) in err
    assert not (tmp_path / "x.html").exists()


def test_a_robot_without_meshes_is_refused(tmp_path, capsys):
    urdf = tmp_path / "bare.urdf"
    joints = "".join(f'<link name="l{k}"/><joint name="j{k}" type="revolute"><parent link="l{k - 1}"/>'
                     f'<child link="l{k}"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="9" velocity="9"/>'
                     "</joint>" for k in range(1, 3))
    urdf.write_text(f'<robot name="bare"><link name="l0"/>{joints}</robot>')
    run = _csv(tmp_path / "run.csv", ["time", "j1.real", "j2.real"], [[0.0, 0.0, 0.0], [0.01, 0.1, 0.2]])
    assert main(["view", str(run), "--robot", str(urdf), "-o", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tfs view: error:") and "no <visual> element" in err and "bare.urdf" in err


def test_view_refuses_to_write_onto_its_input(run_csv, capsys):
    assert main(["view", str(run_csv), "-o", str(run_csv)]) == 2
    assert "tfs view: error:" in capsys.readouterr().err


def test_the_report_says_why_the_3d_view_is_missing_and_keeps_the_rest(monkeypatch):
    import importlib.util
    from types import SimpleNamespace

    from robots.control import Push
    from robots.models import load_robot
    from tfs.app.report import Report
    from tfs.app.report.scenes3d import add_push_scenes

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "meshcat" else real(name, *a))
    robot = load_robot("human")
    run = SimpleNamespace(q=np.zeros((100, robot.nq)), rate_hz=RATE_HZ)
    exp = SimpleNamespace(free=run, pushed=run, indexed=None,
                          pushes=(Push(frame="right_hand", force_n=(0, -80, 0), t_start_s=0.1, t_end_s=0.2),))
    report = Report("r")
    sec = report.section("humanoid").text("the 2D figures")
    add_push_scenes(sec, robot, exp)
    assert sec.failure is None and report.failures == []
    (note,) = [i[1] for i in sec.items if i[0] == "p" and "3D view missing" in i[1]]
    assert 'pip install "tfs-imitation[view]"' in note


def test_embedded_views_share_their_blocks_and_the_markdown_names_them(tmp_path):
    from tfs.app.report import Report

    report = Report("r")
    sec = report.section("s")
    sec.embed("<iframe id='a'></iframe>", "view one", {"lib": "<script id='lib'>1</script>"})
    sec.embed("<iframe id='b'></iframe>", "view two", {"lib": "<script id='lib'>1</script>",
                                                      "d2": "<script id='d2'>2</script>"})
    html_path, md_path = report.write(tmp_path)
    page = html_path.read_text()
    assert page.count("<script id='lib'>") == 1 and page.index("id='lib'") < page.index("id='a'")
    assert page.index("id='d2'") < page.index("id='b'")
    md = md_path.read_text()
    assert "view one: an animated view in the HTML report" in md and "<iframe" not in md
