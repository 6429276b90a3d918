"""The 3D view in a real browser: a report with an embedded scene, loaded in headless Chromium without network,
renders the humanoid and the push arrow, and its animation advances (seeking and playing)."""

import numpy as np
import pytest

from robots.scene3d.browser import BROWSERS, find_browser, screenshot

pytest.importorskip("meshcat", reason='the 3D view needs meshcat-python: pip install "tfs-imitation[view]"')
if find_browser() is None:
    pytest.skip(f"no headless browser on PATH (looked for {', '.join(BROWSERS)}); install one, e.g. "
                "apt-get install chromium", allow_module_level=True)

RATE_HZ = 420.0
SECONDS = 20.0  # long and slow: a playing animation is mid-way whatever the browser's start-up time
PUSH_S = (8.0, 12.0)
SIZE = (900, 900)
FRAME_HEIGHT = 480  # [CSS px]


@pytest.fixture(scope="module")
def report_page(tmp_path_factory):
    """A report with one section embedding a scene: the right arm raised over 20 s, pushed from 8 to 12 s."""
    from robots.control import Push
    from robots.joint_map import load_joint_map
    from robots.models import load_robot
    from robots.scene3d import Scene, actor, frame_indices, push_arrow, robot_visuals, scene_embed
    from tfs.app.report import Report

    robot = load_robot("human")
    jm = load_joint_map(robot)
    t = np.arange(int(SECONDS * RATE_HZ)) / RATE_HZ
    theta = np.zeros((t.size, len(jm.dofs)))
    theta[:, jm.dofs.index("right_shoulder_flexion")] = 1.4 * t / SECONDS
    q = jm.to_q(theta, robot.neutral())
    n = frame_indices(q.shape[0], RATE_HZ).size
    push = Push(frame="right_hand", force_n=(0.0, -80.0, 0.0), t_start_s=PUSH_S[0], t_end_s=PUSH_S[1])
    scene = Scene(title="browser test", fps=25.0, n_frames=n,
                  actors=(actor("run", "run", robot_visuals(robot), q, rate_hz=RATE_HZ),),
                  arrows=(push_arrow("run", robot, push, q, rate_hz=RATE_HZ, n_frames=n),))
    embed = scene_embed(scene, "tfs3d-scene-test", height_px=FRAME_HEIGHT)
    report = Report("3D view")
    report.section("The humanoid").embed(embed.html, "the arm raised", embed.assets)
    html_path, _ = report.write(tmp_path_factory.mktemp("view3d"))
    return html_path


@pytest.fixture(scope="module")
def shots(report_page, tmp_path_factory):
    """The scene at 0 s and 10 s (seeked, paused), and playing, as pixels of the 3D view without its legend and
    control bar."""
    from PIL import Image

    out = tmp_path_factory.mktemp("shots")
    views = {}
    for name, fragment in (("start", "t=0"), ("pushed", "t=10"), ("playing", "play")):
        rgb = np.asarray(Image.open(screenshot(report_page, out / f"{name}.png", fragment=fragment, size=SIZE))
                         .convert("RGB")).astype(float)
        sky = np.flatnonzero(np.mean(rgb[..., 2] - rgb[..., 0] > 40, axis=1) > 0.3)  # the view's background
        assert sky.size > 100, f"no 3D view in the {name} screenshot {out / name}.png"
        views[name] = rgb[sky[0] + 70:sky[0] + FRAME_HEIGHT - 40]
    return views


def _red(rgb):
    return int(np.sum((rgb[..., 0] > 150) & (rgb[..., 1] < 70) & (rgb[..., 2] < 70)))


def test_the_scene_renders_and_the_arrow_shows_while_the_push_acts(shots):
    start, pushed = shots["start"], shots["pushed"]
    assert start.std() > 20 and pushed.std() > 20  # not blank: sky, floor and the humanoid
    assert _red(start) == 0 and _red(pushed) > 200  # the red arrow only while the push acts
    moved = np.abs(pushed - start).max(axis=2) > 30
    assert moved.mean() > 0.005  # the arm is elsewhere at 10 s


def test_the_animation_advances_when_played(shots):
    start, playing = shots["start"], shots["playing"]
    assert (np.abs(playing - start).max(axis=2) > 30).mean() > 0.002


def test_the_first_frame_is_shown_without_an_address_fragment(shots, report_page, tmp_path):
    from PIL import Image

    rgb = np.asarray(Image.open(screenshot(report_page, tmp_path / "plain.png", size=SIZE)).convert("RGB"))
    sky = np.flatnonzero(np.mean(rgb[..., 2].astype(float) - rgb[..., 0] > 40, axis=1) > 0.3)
    plain = rgb[sky[0] + 70:sky[0] + FRAME_HEIGHT - 40].astype(float)
    assert (np.abs(plain - shots["start"]).max(axis=2) > 30).mean() < 0.001  # the pose at 0 s, no arrow
