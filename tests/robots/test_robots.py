"""Tests of robots/: loading, joint maps (FK sign checks), the cylinder body, computed-torque control."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from tests.support import ATOL_RIGID_BODY_PATHS

from robots.body import body_links, body_urdf, write_body_urdf
from robots.control import (ControlSettings, HoldPlanner, Push, TimeIndexedPlanner, TorqueSaturationWarning,
                            external_forces, integrate_held_torque, simulate)
from robots.joint_map import CANONICAL_DOFS, JOINT_MAP_DIR, identity_joint_map, joint_map_from_dict, \
    load_joint_map
from robots.models import ROBOTS, RobotError, available_robots, load_body, load_robot

RIGHT_ARM = ("right_shoulder_flexion", "right_shoulder_abduction", "right_shoulder_rotation", "right_elbow_flexion")
MAPPED_ROBOTS = sorted(p.stem for p in JOINT_MAP_DIR.glob("*.json"))
PD_400_40 = dict(kp=400.0, kd=40.0)  # the gains these tests were measured with


@pytest.fixture(scope="module")
def human():
    return load_robot("human")


# ---------------------------------------------------------------- loading


def test_human_loads_fixed_at_pelvis_with_gravity_minus_y(human):
    assert human.nq == human.nv == 36
    assert human.root_link == "middle_pelvis"
    assert human.mass_kg == pytest.approx(74.712)
    np.testing.assert_allclose(human.gravity, [0.0, -9.81, 0.0])
    np.testing.assert_allclose(human.model.gravity.linear, [0.0, -9.81, 0.0])
    i = human.joint_index("right_shoulder_Z")
    assert human.effort_limits[i] == 92.0


@pytest.mark.parametrize("name", available_robots())
def test_every_named_robot_loads_with_right_arm_and_hand_frames(name):
    robot = load_robot(name)
    assert robot.nq == robot.nv > 0
    for frame in robot.hand_frames:
        robot.frame_id(frame)
    assert any("r" in j.lower() and ("shoulder" in j.lower() or "arm" in j.lower()) for j in robot.joint_names)


def test_unknown_robot_name_is_a_clear_error():
    with pytest.raises(RobotError, match="unknown robot 'humna'.*did you mean human"):
        load_robot("humna")


def test_bad_urdf_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(RobotError, match="not a valid URDF"):
        load_robot(bad)
    with pytest.raises(RobotError, match="not found"):
        load_robot(tmp_path / "missing.urdf")
    notrobot = tmp_path / "n.urdf"
    notrobot.write_text("<sdf/>")
    with pytest.raises(RobotError, match="expected <robot>"):
        load_robot(notrobot)


def test_urdf_path_with_root_and_gravity(human, tmp_path):
    robot = load_robot(human.urdf_path, root_link="middle_pelvis", gravity=(0, -9.81, 0))
    assert robot.nv == 36
    with pytest.raises(RobotError, match="not the URDF root link"):
        load_robot(human.urdf_path, root_link="right_hand")
    with pytest.raises(RobotError, match="gravity"):
        load_robot(human.urdf_path, gravity=(0, 1))


def test_unknown_frame_lists_similar_names(human):
    with pytest.raises(RobotError, match="no frame 'right_hnd'.*right_hand"):
        human.frame_id("right_hnd")


# ---------------------------------------------------------------- joint maps


def test_unknown_joint_in_map_is_a_clear_error(human):
    with pytest.raises(RobotError, match="no joint 'right_shoulder_Q'.*right_shoulder_"):
        joint_map_from_dict(human, {"right_shoulder_flexion": {"joint": "right_shoulder_Q"}})
    with pytest.raises(RobotError, match="sign must be"):
        joint_map_from_dict(human, {"right_shoulder_flexion": {"joint": "right_shoulder_Z", "sign": 2}})
    with pytest.raises(RobotError, match="more than one DOF"):
        joint_map_from_dict(human, {"a": {"joint": "right_shoulder_Z"}, "b": {"joint": "right_shoulder_Z"}})
    with pytest.raises(RobotError, match="no joint map"):
        load_joint_map(load_robot("romeo"))


def test_joint_map_round_trip(human):
    jm = load_joint_map(load_robot("g1"))
    theta = np.random.default_rng(3).uniform(-1, 1, (5, len(jm)))
    np.testing.assert_allclose(jm.from_q(jm.to_q(theta)), theta, atol=1e-15)
    assert set(jm.dofs) == set(CANONICAL_DOFS)


def _wrist(robot, q, side):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    frame = robot.hand_frames[0 if side == "right" else 1]
    return data.oMf[robot.frame_id(frame)].translation.copy()


def _shoulder(robot, jm, q, side):
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    joint = jm.joints[jm.dofs.index(f"{side}_shoulder_flexion")]
    return data.oMi[robot.model.getJointId(joint)].translation.copy()


def _axes(robot):
    """(up, anterior, lateral-right) unit vectors in world coordinates."""
    if robot.gravity[1] < 0:  # ISB: Y up, X anterior, Z right
        return np.array([0, 1.0, 0]), np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    return np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), np.array([0, -1.0, 0])  # REP-103: Z up, Y left


@pytest.mark.parametrize("name", MAPPED_ROBOTS)
@pytest.mark.parametrize("side", ["right", "left"])
def test_joint_map_signs(name, side):
    """The FK checks of robots/data/joint_maps/README.md: each positive canonical angle moves the wrist as
    anatomy says, starting from the anatomical posture (canonical 0 of the mapped DOFs)."""
    robot = load_robot(name)
    jm = load_joint_map(robot)
    up, anterior, right = _axes(robot)
    lateral = right if side == "right" else -right
    medial = -lateral
    n = len(jm)

    def posture(**angles):
        theta = np.zeros(n)
        for dof, value in angles.items():
            theta[jm.dofs.index(f"{side}_{dof}")] = value
        return jm.to_q(theta)

    w0 = _wrist(robot, posture(), side)
    d = _wrist(robot, posture(shoulder_flexion=0.3), side) - w0
    assert d @ anterior > 0.05 and d @ up > 0
    d = _wrist(robot, posture(shoulder_abduction=0.3), side) - w0
    assert d @ lateral > 0.05 and d @ up > 0
    bent = _wrist(robot, posture(elbow_flexion=math.pi / 2), side)
    d = _wrist(robot, posture(elbow_flexion=math.pi / 2, shoulder_rotation=0.3), side) - bent
    assert d @ medial > 0.03
    s0 = _shoulder(robot, jm, posture(), side)
    w1 = _wrist(robot, posture(elbow_flexion=0.3), side)
    assert np.linalg.norm(w1 - s0) < np.linalg.norm(w0 - s0) and (w1 - w0) @ anterior > 0.02
    # canonical 0 is the straight arm: the shoulder-wrist distance is maximal there (within 0.05 rad).
    dist = [np.linalg.norm(_wrist(robot, posture(elbow_flexion=a), side) - s0) for a in (-0.05, 0.0, 0.05)]
    assert dist[1] >= max(dist[0], dist[2]) - 1e-4


# ---------------------------------------------------------------- the cylinder body


def test_body_mass_and_cylinder_inertias_match_formulas(tmp_path):
    H, M = 1.80, 80.0
    robot = load_body(height_m=H, mass_kg=M, path=tmp_path / "body.urdf")
    assert robot.mass_kg == pytest.approx(M, rel=1e-12)
    assert robot.nv == 29
    links = {c.name: c for c in body_links(height_m=H, mass_kg=M)}
    xml = ET.parse(tmp_path / "body.urdf").getroot()
    model = robot.model
    for name, c in links.items():
        # radius from the water density
        assert 1000.0 * math.pi * c.radius_m**2 * c.length_m == pytest.approx(c.mass_kg, rel=1e-12)
        inertia = xml.find(f"link[@name='{name}']/inertial/inertia")
        assert float(inertia.get("ixx")) == pytest.approx(c.mass_kg * (3 * c.radius_m**2 + c.length_m**2) / 12)
        assert float(inertia.get("iyy")) == pytest.approx(float(inertia.get("ixx")))
        assert float(inertia.get("izz")) == pytest.approx(c.mass_kg * c.radius_m**2 / 2)
        # Pinocchio's inertia of the body: same mass, centre, and the cylinder tensor in link axes
        frame = model.frames[robot.frame_id(name)]
        inert = model.inertias[frame.parentJoint]
        # the frame is the child link of its joint, so the joint's inertia is this link alone
        assert inert.mass == pytest.approx(c.mass_kg, rel=1e-12)
        np.testing.assert_allclose(inert.lever, c.centre_m, atol=1e-12)
        np.testing.assert_allclose(inert.inertia, c.inertia_link_frame(), atol=1e-12)
    assert sum(c.mass_kg for c in links.values()) == pytest.approx(M)


def test_body_urdf_is_deterministic_and_validates():
    assert body_urdf(height_m=1.7, mass_kg=70) == body_urdf(height_m=1.7, mass_kg=70)
    with pytest.raises(ValueError, match="height_m"):
        body_urdf(height_m=-1.0)
    assert write_body_urdf() == write_body_urdf()


# ---------------------------------------------------------------- control


def _min_jerk(t, T, a, b):
    s = np.clip(t / T, 0, 1)
    pos = a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    vel = (b - a) * (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    acc = (b - a) * (60 * s - 180 * s**2 + 120 * s**3) / T**2
    return pos, vel, acc


def _reach(rate_hz=420.0, duration_s=1.5, T=1.0):
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    a = np.array([0.0, 0.0, 0.0, 0.3])
    b = np.array([0.9, 0.4, 0.3, 1.2])
    cols = [_min_jerk(t, T, a[i], b[i]) for i in range(4)]
    return tuple(np.stack([c[j] for c in cols], axis=1) for j in range(3))


@pytest.fixture(scope="module")
def arm(human):
    jm = load_joint_map(human, dofs=RIGHT_ARM)
    q0 = jm.to_q([0.0, 0.0, 0.0, 0.3])
    return jm, q0


def test_computed_torque_tracks_smooth_reference(human, arm):
    jm, q0 = arm
    theta, theta_d, theta_dd = _reach()
    res = simulate(human, jm, TimeIndexedPlanner(theta, theta_d, theta_dd), duration_s=1.5, q0=q0,
                   control=ControlSettings(**PD_400_40))
    rms_deg = np.degrees(np.sqrt(np.mean(res.tracking_error**2)))
    assert rms_deg < 0.1
    assert not res.saturation.any_saturated
    # the undriven joints hold the posture
    others = np.setdiff1d(np.arange(human.nv), jm.index)
    assert np.max(np.abs(res.q[:, others] - q0[others])) < 1e-3
    assert res.q_real.shape == res.q_desired.shape == res.tau.shape == (630, 4)


def test_skipping_redundant_aba_changes_nothing(human, arm):
    jm, q0 = arm
    theta, theta_d, theta_dd = _reach(duration_s=0.5)
    kw = dict(duration_s=0.5, q0=q0)
    fast = simulate(human, jm, TimeIndexedPlanner(theta, theta_d, theta_dd), control=ControlSettings(**PD_400_40), **kw)
    slow = simulate(human, jm, TimeIndexedPlanner(theta, theta_d, theta_dd),
                    control=ControlSettings(**PD_400_40, skip_redundant_aba=False), **kw)
    np.testing.assert_allclose(fast.q, slow.q, atol=ATOL_RIGID_BODY_PATHS)


def test_push_fext_equals_jacobian_transpose(human):
    rng = np.random.default_rng(7)
    q = rng.uniform(-0.5, 0.5, human.nv)
    v = rng.uniform(-1, 1, human.nv)
    tau = rng.uniform(-5, 5, human.nv)
    push = Push(frame="right_hand", force_n=(10.0, -80.0, 25.0), t_start_s=0.0, t_end_s=1.0)
    model, data = human.model, human.model.createData()
    qdd_fext = pin.aba(model, data, q, v, tau, external_forces(human, q, [push], 0.5))
    J = pin.computeFrameJacobian(model, data, q, human.frame_id("right_hand"), pin.LOCAL_WORLD_ALIGNED)
    qdd_jt = pin.aba(model, data, q, v, tau + J[:3].T @ push.force_n)
    np.testing.assert_allclose(qdd_fext, qdd_jt, atol=ATOL_RIGID_BODY_PATHS)
    # outside the window: no force
    qdd_none = pin.aba(model, data, q, v, tau, external_forces(human, q, [push], 1.5))
    np.testing.assert_allclose(qdd_none, pin.aba(model, data, q, v, tau), atol=1e-12)


def test_push_deflects_wrist_and_arm_recovers(human, arm):
    jm, q0 = arm
    push = Push(frame="right_hand", force_n=(0.0, -80.0, 0.0), t_start_s=0.5, t_end_s=1.0)
    res = simulate(human, jm, HoldPlanner(), duration_s=2.5, q0=q0, pushes=[push], control=ControlSettings(**PD_400_40))
    err = np.abs(res.tracking_error).max(axis=1)
    t = res.time_s
    assert err[t < 0.5].max() < 1e-6
    assert err[(t > 0.5) & (t < 1.05)].max() > np.radians(5)  # clearly deflected
    assert err[t > 2.0].max() < np.radians(0.1)  # recovered after the release
    wrist_y = [_wrist(human, res.q[k], "right")[1] for k in (0, int(0.99 * 420))]
    assert wrist_y[1] < wrist_y[0] - 0.01  # pushed down (-Y)


def test_saturation_is_reported(human, arm):
    """Arm torques limited to 5 N m (the reach needs 8 N m at the shoulder): clipped, reported, warned."""
    jm, q0 = arm
    theta, theta_d, theta_dd = _reach()
    lim = np.array(human.effort_limits)
    lim[jm.index] = 5.0
    sim_s = 1.5  # simulated time, not wall-clock time
    with pytest.warns(TorqueSaturationWarning, match="right_shoulder_Z"):
        res = simulate(human, jm, TimeIndexedPlanner(theta, theta_d, theta_dd), duration_s=sim_s, q0=q0,
                       control=ControlSettings(**PD_400_40, torque_limits=lim))
    rep = res.saturation
    assert rep.any_saturated and rep.saturated_joints[0] == "right_shoulder_Z"
    i = human.joint_index("right_shoulder_Z")
    # saturated for a sizeable part of the simulated reach (over 1/15 of its control periods), never longer
    saturated_fraction = rep.saturated_time_s[i] / res.duration_s  # simulated over simulated time
    assert rep.peak_abs_tau_nm[i] > 5.0 and 0.1 / sim_s < saturated_fraction <= 1.0
    assert np.max(np.abs(res.tau[:, 0])) <= 5.0 + 1e-12
    assert np.degrees(np.sqrt(np.mean(res.tracking_error**2))) > 1.0  # the weak arm cannot follow
    unlimited = simulate(human, jm, TimeIndexedPlanner(theta, theta_d, theta_dd), duration_s=sim_s, q0=q0,
                         control=ControlSettings(**PD_400_40))
    assert not unlimited.saturation.any_saturated


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow on the way to the error
def test_divergence_is_a_clear_error(human, arm):
    jm, q0 = arm
    with pytest.raises(RobotError, match="diverged"):
        # h^2 Kp = 57 > 4: outside semi-implicit Euler's stability region, torques unlimited
        simulate(human, jm, HoldPlanner(theta=[0.5, 0.0, 0.0, 0.3]), duration_s=1.0, q0=q0,
                 control=ControlSettings(kp=1e7, kd=0.0, torque_limits=np.inf))


def test_bad_settings_are_clear_errors(human, arm):
    jm, q0 = arm
    with pytest.raises(RobotError, match="joint map is for robot"):
        simulate(load_robot("g1"), jm, HoldPlanner(), duration_s=0.1)
    with pytest.raises(RobotError, match="integrator"):
        simulate(human, jm, HoldPlanner(), duration_s=0.1, control=ControlSettings(integrator="euler"))
    with pytest.raises(RobotError, match="no frame"):
        simulate(human, jm, HoldPlanner(), duration_s=0.1, pushes=[Push(frame="wrist", force_n=(0, 0, 1),
                                                                            t_start_s=0, t_end_s=1)])
    with pytest.raises(RobotError, match="planner samples at"):
        simulate(human, jm, TimeIndexedPlanner(np.zeros((10, 4)), rate_hz=100), duration_s=0.1)
    with pytest.raises(RobotError, match="expected"):
        simulate(human, jm, HoldPlanner(theta=np.zeros(3)), duration_s=0.1)


def test_progress_callback(human, arm):
    jm, q0 = arm
    seen = []
    simulate(human, jm, HoldPlanner(), duration_s=2.2, q0=q0, progress=lambda t, T: seen.append((t, T)),
             control=ControlSettings(**PD_400_40))
    assert [round(t, 6) for t, _ in seen] == [1.0, 2.0, 2.2]


def test_integrator_convergence_order(human):
    """Error vs step with the torque held: order 1 for semi-implicit Euler, 4 for RK4."""
    rng = np.random.default_rng(11)
    q = rng.uniform(-0.3, 0.3, human.nv)
    v = rng.uniform(-0.5, 0.5, human.nv)
    tau = np.zeros(human.nv)
    T = 0.25
    q_ref, _ = integrate_held_torque(human, q, v, tau, duration_s=T, steps=2048, integrator="rk4")
    for integrator, order, steps in (("semi_implicit_euler", 1.0, (64, 128, 256)), ("rk4", 4.0, (16, 32, 64))):
        errs = [np.max(np.abs(integrate_held_torque(human, q, v, tau, duration_s=T, steps=s,
                                                    integrator=integrator)[0] - q_ref)) for s in steps]
        observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        assert np.all(np.abs(observed - order) < 0.3), (integrator, observed)


def test_rk4_closed_loop_agrees_with_default(human, arm):
    """The default (semi-implicit Euler, 1 substep) against RK4 with 16 substeps: the integrator error is small
    against the effect measured (tracking without a push, deflection with the 80 N push)."""
    jm, q0 = arm
    theta, theta_d, theta_dd = _reach(duration_s=1.0)
    push = Push(frame="right_hand", force_n=(0.0, -80.0, 0.0), t_start_s=0.3, t_end_s=0.8)
    runs = {}
    for pushes in ((), (push,)):
        for integrator, substeps in (("semi_implicit_euler", 1), ("semi_implicit_euler", 8), ("rk4", 16)):
            runs[(bool(pushes), integrator, substeps)] = simulate(
                human, jm, TimeIndexedPlanner(theta, theta_d, theta_dd), duration_s=1.0, q0=q0, pushes=pushes,
                control=ControlSettings(**PD_400_40, integrator=integrator, substeps=substeps))

    def diff(p, integrator, substeps):
        return np.max(np.abs(runs[(p, integrator, substeps)].q_real - runs[(p, "rk4", 16)].q_real))

    assert diff(False, "semi_implicit_euler", 1) < 2e-3  # measured 1.0e-3 rad
    deflection = np.max(np.abs(runs[(True, "rk4", 16)].tracking_error))
    assert deflection > 0.5  # measured 1.0 rad
    assert diff(True, "semi_implicit_euler", 1) < 0.05 * deflection  # measured 0.026 rad
    assert diff(True, "semi_implicit_euler", 8) < diff(True, "semi_implicit_euler", 1) / 4  # first order


def test_all_joints_driven_identity_map(human):
    jm = identity_joint_map(human)
    res = simulate(human, jm, HoldPlanner(), duration_s=0.5, control=ControlSettings(**PD_400_40))
    assert res.q_real.shape == (210, 36)
    assert np.max(np.abs(res.tracking_error)) < 1e-9


def test_robot_registry_lists_every_map():
    for name in MAPPED_ROBOTS:
        assert name in ROBOTS
