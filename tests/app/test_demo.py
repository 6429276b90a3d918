"""The main job: the report a user reads is the one this test builds (quick mode), and its content is checked."""

import base64
import html.parser
import re

import pytest
from tests.support import assert_plot_drawn

from tfs.app.report import DemoSettings, OutputExistsError, run_demo, run_report

EXPECTED_SECTIONS = [
    "What this is",
    "The movement model (segments, sub-goals, fit error)",
    "Figures 1 and 3: the primitives, and a perturbed plan",
    "Figure 2: fit of a real elbow reach",
    "Stability claims (proofs/)",
    "The humanoid: computed-torque control at 420 Hz, and the push (Figure 6)",
    "Coupling terms: reaching around an obstacle",
    "The whole body: a UI-PRMD exercise with every mapped DOF driven",
    "The Virtual Trainer: a patient's execution scored, and the corrected demonstration",
    "What this run used",
]
EXPECTED_FIGURES = ["figure1.png", "figure2.png", "figure3.png", "figure5.png", "figure6.png", "torques.png",
                    "postures.png", "obstacle.png", "whole_body_postures.png", "whole_body_traces.png",
                    "trainer_comparison.png", "trainer_postures.png", "trainer_angles.png"]

pytestmark = pytest.mark.slow  # the quick demo, built once for the module


class _Images(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.srcs, self.h2 = [], []
        self._in_h2 = False

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.srcs.append(dict(attrs).get("src", ""))
        self._in_h2 = tag == "h2"

    def handle_data(self, data):
        if self._in_h2:
            self.h2.append(data)
            self._in_h2 = False


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    run = run_demo(out, settings=DemoSettings(quick=True, command_line="pytest"), force=True,
                   log=lambda _msg: None)
    return out, run.html_path, run.failures


def test_quick_demo_has_no_failed_stage(quick_report):
    _, _, failures = quick_report
    assert failures == ()


def test_html_is_self_contained_with_every_image(quick_report):
    _, html_path, _ = quick_report
    parser = _Images()
    parser.feed(html_path.read_text())
    assert [h.replace("&#x27;", "'") for h in parser.h2] == EXPECTED_SECTIONS
    assert len(parser.srcs) == len(EXPECTED_FIGURES)
    for src in parser.srcs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_markdown_twin_references_existing_drawn_images(quick_report):
    out, _, _ = quick_report
    md = (out / "report.md").read_text()
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert sorted(p.split("/")[-1] for p in refs) == sorted(EXPECTED_FIGURES)
    for ref in refs:
        assert (out / ref).is_file()
        assert_plot_drawn(out / ref)


def test_report_states_the_numbers_of_the_run(quick_report):
    out, _, _ = quick_report
    md = (out / "report.md").read_text()
    assert "T0.eq6_literal | REFUTED" in md  # the paper's typo, refuted with a witness
    assert "T2.signed_weights_mixture_stable | REFUTED" in md  # the counterexample to the robustness claim
    for policy in ("timed", "triggered"):  # Figure 6's recovery, delayed by each policy's delay
        assert re.search(rf"\| TFS, {policy} \| [0-9.]+ \| ([0-9.]+|never) \| [0-9.]+ \| [0-9]+ / [0-9]+ \|", md)
    assert "segment switch at" in md  # the push is placed over a sub-goal switch
    m = re.search(r"Smallest clearance (-?[0-9.]+) mm with it, (-?[0-9.]+) mm without; joint limits kept", md)
    assert m and float(m.group(1)) > 0 > float(m.group(2))  # the hand goes around the sphere it would have hit
    assert "sha256" in md and "version casadi" in md
    assert re.search(r"Score [0-9]+ / 100", md) and "right shoulder flexion moves" in md
    whole = re.search(r"the (\d+) columns that a joint map of human drives.*Tracking RMS: at most ([0-9.]+) deg.*"
                      r"non-finite values: 0; peak torque / URDF limit ([0-9.]+)", md)
    assert whole and int(whole.group(1)) == 22 and float(whole.group(2)) <= 0.1 and float(whole.group(3)) < 1.0
    assert (out / "model.json").is_file()


def test_existing_output_is_not_overwritten(tmp_path):
    (tmp_path / "keep.txt").write_text("user data")
    with pytest.raises(OutputExistsError, match="--force"):
        run_demo(tmp_path, settings=DemoSettings(quick=True), log=lambda _m: None)
    assert (tmp_path / "keep.txt").read_text() == "user data"


def test_a_failed_stage_is_named_in_the_report(tmp_path, monkeypatch):
    def broken(*_a, **_k):
        raise RuntimeError("simulated failure")

    monkeypatch.setattr("tfs.figures.figure3_data", broken)
    run = run_report(None, tmp_path / "paper", settings=DemoSettings(quick=True), log=lambda _m: None)
    html_path, failures = run.html_path, run.failures
    assert [f.stage for f in failures] == ["figures 1, 3"]
    assert "Stage <code>figures 1, 3</code> FAILED" in html_path.read_text()
    assert "simulated failure" in (tmp_path / "paper" / "report.md").read_text()
    assert "Stability claims (proofs/)" in html_path.read_text()  # the other stages still ran
