"""robots.scene3d: the URDF's visuals (each mesh once), a run as frames, pushes as arrows, the offline page."""

import json
import re

import numpy as np
import pinocchio as pin
import pytest

from robots.control import Push
from robots.joint_map import load_joint_map
from robots.models import load_robot
from robots.scene3d import (NoVisualsError, Scene, ViewUnavailableError, actor, frame_indices, live_commands,
                            push_arrow, robot_visuals, scene_commands, scene_embed, scene_page, show_live)
from robots.scene3d.scene import POSITION_DECIMALS

pytest.importorskip("meshcat", reason='the page needs meshcat-python: pip install "tfs-imitation[view]"')

RATE_HZ = 420.0


@pytest.fixture(scope="module")
def human():
    robot = load_robot("human")
    return robot, robot_visuals(robot), load_joint_map(robot)


def _arm_run(jm, robot, seconds=2.0):
    t = np.arange(int(seconds * RATE_HZ)) / RATE_HZ
    theta = np.zeros((t.size, len(jm.dofs)))
    theta[:, jm.dofs.index("right_shoulder_flexion")] = 1.2 * t / seconds
    theta[:, jm.dofs.index("right_elbow_flexion")] = 0.8 * t / seconds
    return jm.to_q(theta, robot.neutral())


def test_every_mesh_file_is_held_once_and_every_visual_is_drawn(human):
    robot, vis, _ = human
    urdf = robot.urdf_path.read_text()
    n_visual = urdf.count("<visual")
    assert len(vis.visuals) == n_visual == 23
    files = set(re.findall(r'filename="[^"]*/([^/"]+\.STL)"', urdf))
    assert {v.mesh for v in vis.visuals} == set(vis.meshes) and len(vis.meshes) <= len(files)
    contents = [b for b in vis.meshes.values()]
    assert len(set(contents)) == len(contents)  # one key per distinct file content
    assert -1.2 < vis.floor_m < -0.9  # the soles, about 1 m below the pelvis


def test_the_cylinder_body_is_drawn_as_its_cylinders():
    from robots.body import body_links

    robot = load_robot("cylinder_body")
    vis = robot_visuals(robot)
    assert vis.meshes == {} and {v.kind for v in vis.visuals} == {"cylinder"}
    radii = sorted(round(v.size[0], 9) for v in vis.visuals)
    assert radii == sorted(round(c.radius_m, 9) for c in body_links())


def test_a_urdf_without_visuals_is_refused_with_a_clear_message(tmp_path):
    urdf = tmp_path / "bare.urdf"
    urdf.write_text('<robot name="bare"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
                    '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
                    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
    with pytest.raises(NoVisualsError, match="no <visual> element"):
        robot_visuals(load_robot(urdf))


def test_frames_are_the_nearest_control_periods():
    idx = frame_indices(421, 420.0, 25.0)  # 1 s: frames at 0, 0.04, ..., 1.0 s
    assert idx.size == 26 and idx[0] == 0 and idx[-1] == 420
    assert np.array_equal(idx, np.rint(np.arange(26) * 420 / 25).astype(int))


def test_actor_poses_are_the_forward_kinematics_and_still_joints_are_placed_once(human):
    robot, vis, jm = human
    q = _arm_run(jm, robot)
    a = actor("run", "run", vis, q, rate_hz=RATE_HZ)
    moving = [j for j, p in a.poses.items() if p.shape[0] > 1]
    names = {robot.model.names[j] for j in moving}
    assert names and all(n.startswith("right_") for n in names)  # only the right arm moves
    data = robot.model.createData()
    idx = frame_indices(q.shape[0], RATE_HZ)
    for f in (0, len(idx) // 2, len(idx) - 1):
        pin.forwardKinematics(robot.model, data, q[idx[f]])
        for j in moving:
            pose = a.poses[j][f]
            assert np.allclose(pose[:3], data.oMi[j].translation, atol=10 ** -POSITION_DECIMALS)
            rot = pin.Quaternion(pose[6], *pose[3:6]).normalized().toRotationMatrix()
            assert np.allclose(rot, data.oMi[j].rotation, atol=1e-3)


def test_push_arrow_acts_in_its_window_at_the_hand(human):
    robot, vis, jm = human
    q = _arm_run(jm, robot)
    push = Push(frame="right_hand", force_n=(0.0, -80.0, 0.0), t_start_s=0.5, t_end_s=1.2)
    n = frame_indices(q.shape[0], RATE_HZ).size
    arrow = push_arrow("run", robot, push, q, rate_hz=RATE_HZ, n_frames=n)
    t = frame_indices(q.shape[0], RATE_HZ) / RATE_HZ
    assert np.array_equal(arrow.active, (t >= 0.5) & (t < 1.2))
    assert arrow.length_m == pytest.approx(0.4) and np.allclose(arrow.direction, [0, -1, 0])
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q[frame_indices(q.shape[0], RATE_HZ)[-1]])
    assert np.allclose(arrow.tip_m[-1], data.oMf[robot.frame_id("right_hand")].translation, atol=1e-4)


def _scene(human, seconds=2.0):
    robot, vis, jm = human
    q = _arm_run(jm, robot, seconds)
    n = frame_indices(q.shape[0], RATE_HZ).size
    push = Push(frame="right_hand", force_n=(0.0, -80.0, 0.0), t_start_s=0.5, t_end_s=1.2)
    return Scene(title="test", fps=25.0, n_frames=n, actors=(
        actor("run", "run", vis, q, rate_hz=RATE_HZ),
        actor("ghost", "ghost", vis, q[::-1], rate_hz=RATE_HZ, opacity=0.35, moving_only=True)),
        arrows=(push_arrow("run", robot, push, q, rate_hz=RATE_HZ, n_frames=n),))


def test_commands_reference_the_mesh_library_and_animate_the_moving_joints(human):
    scene = _scene(human)
    cmds = scene_commands(scene)
    objects = [c for c in cmds if c["type"] == "set_object"]
    meshes = [g["data"]["$mesh"] for c in objects for g in c["object"]["geometries"]
              if g["type"] == "_meshfile_geometry"]
    vis = scene.actors[0].visuals
    ghost_joints = scene.actors[1].drawn_joints()
    assert set(ghost_joints) == {j for j, p in scene.actors[1].poses.items() if p.shape[0] > 1}
    n_ghost = sum(1 for v in vis.visuals if v.joint in ghost_joints)
    assert len(meshes) == len(vis.visuals) + n_ghost and set(meshes) <= set(vis.meshes)
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    paths = [a["path"] for a in anim["animations"]]
    assert len(paths) == 2 * len(ghost_joints) + 1  # run and ghost per moving joint, and the arrow
    for a in anim["animations"]:
        for track in a["clip"]["tracks"]:
            if track["type"] != "bool":
                width = {"vector3": 3, "quaternion": 4}[track["type"]]
                assert len(track["values"]) == width * scene.n_frames == width * len(track["times"])
    json.dumps(cmds)  # plain JSON


def test_page_is_self_contained_and_holds_each_mesh_once(human):
    scene = _scene(human)
    page = scene_page(scene)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", page))
    assert urls <= {"http://www.w3.org/1999/xhtml"}  # an XML namespace name, not a resource
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", page)
    for key in scene.actors[0].visuals.meshes:
        assert page.count(f'id="tfs3d-mesh-{key}"') == 1
    embed = scene_embed(scene, "s1")
    assert embed.html.startswith("<iframe") and "tfs3d-js" in embed.assets and "s1" in embed.assets


def test_without_meshcat_the_page_names_the_install_command(human, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "meshcat" else real(name, *a))
    with pytest.raises(ViewUnavailableError, match=r'pip install "tfs-imitation\[view\]"'):
        scene_page(_scene(human))


def test_live_viewer_gets_the_commands_with_the_mesh_bytes(human):
    scene = _scene(human)

    class Window:
        sent = []

        def send(self, cmd):
            self.sent.append(cmd.lower())

    class Viewer:
        window = Window()

        def delete(self):
            pass

    show_live(scene, visualizer=Viewer())
    sent = Viewer.window.sent
    assert len(sent) == len(live_commands(scene)) == len(scene_commands(scene))
    blobs = [g["data"] for c in sent if c["type"] == "set_object" for g in c["object"]["geometries"]
             if g["type"] == "_meshfile_geometry"]
    assert blobs and all(isinstance(b, bytes) and b in scene.actors[0].visuals.meshes.values() for b in blobs)
    assert sent[-1]["type"] == "set_animation" and sent[-1]["options"]["play"] is True
