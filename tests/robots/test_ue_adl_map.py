"""The UE-ADL forearm and wrist columns on human.urdf and the cylinder body: loaded with ``all_columns``, mapped,
and each mapped joint's direction checked by forward kinematics (pronation, flexion, radial deviation)."""

import numpy as np
import pinocchio as pin
import pytest

from robots.joint_map import load_joint_map_for, mapped_dofs
from robots.models import load_body, load_robot
from tfs.datasets import UE_ADL_EXTRA_COLUMNS, bundled, load_recording, load_ue_adl

DRINKING = bundled("ADL007DR2angles.csv")
LATERAL = {"right": 1.0, "left": -1.0}  # +Z is to the right on both robots (ISB axes: X anterior, Y up)


@pytest.fixture(scope="module", params=["human", "cylinder_body"])
def robot(request):
    return load_robot("human") if request.param == "human" else load_body()


def _hand(robot, q, side):
    """The hand's placement, and a point 8 cm beyond the wrist along the forearm (world) [m]."""
    m, d = robot.model, robot.model.createData()
    pin.forwardKinematics(m, d, q)
    pin.updateFramePlacements(m, d)
    hand = pin.SE3(d.oMf[robot.frame_id(robot.hand_frames[0 if side == "right" else 1])])
    return hand, d


def _distal_point(robot, side):
    """A point of the hand 8 cm distal of the wrist at the zero posture (along elbow -> wrist), hand frame [m]."""
    hand, d = _hand(robot, robot.neutral(), side)
    forearm = robot.model.getJointId(load_joint_map_for(robot, [f"{side}_forearm_rotation"]).joints[0])
    elbow = d.oMi[forearm].translation
    down = (hand.translation - elbow) / np.linalg.norm(hand.translation - elbow)
    return hand.actInv(hand.translation + 0.08 * down)


def _move(robot, dof, angle, side, q=None):
    jm = load_joint_map_for(robot, [dof])
    q = robot.neutral() if q is None else q
    h0, _ = _hand(robot, q, side)
    h1, _ = _hand(robot, jm.to_q(np.array([angle]), q), side)
    p = _distal_point(robot, side)
    return h1.act(p) - h0.act(p), pin.log3(h1.rotation @ h0.rotation.T)


@pytest.mark.parametrize("side", ["right", "left"])
def test_forearm_rotation_pronates(robot, side):
    # pronation by the right-hand rule: about the proximal-pointing forearm axis on the right, distal on the left;
    # checked with the elbow at 90 deg (forearm pointing forward)
    q = load_joint_map_for(robot, [f"{side}_elbow_flexion"]).to_q(np.array([np.pi / 2]), robot.neutral())
    _, rot = _move(robot, f"{side}_forearm_rotation", 0.3, side, q)
    proximal = np.array([-1.0, 0.0, 0.0])  # the forearm points anteriorly (+X)
    expected = 0.3 * proximal * (1.0 if side == "right" else -1.0)
    assert np.allclose(rot, expected, atol=1e-6)


@pytest.mark.parametrize("side", ["right", "left"])
def test_wrist_flexion_moves_the_hand_anteriorly(robot, side):
    dp, _ = _move(robot, f"{side}_wrist_flexion", 0.3, side)
    assert dp[0] > 0.015 and abs(dp[2]) < 1e-6


@pytest.mark.parametrize("side", ["right", "left"])
def test_radial_deviation_moves_the_hand_laterally(robot, side):
    dp, _ = _move(robot, f"{side}_wrist_deviation", 0.3, side)
    assert LATERAL[side] * dp[2] > 0.015 and abs(dp[0]) < 1e-6


def test_all_columns_load_the_forearm_wrist_and_scapula():
    rec = load_ue_adl(DRINKING, all_columns=True)
    assert rec.joint_names[:4] == load_ue_adl(DRINKING).joint_names
    assert rec.joint_names[4:] == tuple(f"right_{k}" for k in UE_ADL_EXTRA_COLUMNS)
    # the forearm column as recorded, in radians (first data row: -26.7556... deg)
    assert rec.angles_rad[0, rec.joint_names.index("right_forearm_rotation")] == pytest.approx(
        np.deg2rad(-26.7556452994147))
    sel = load_recording(DRINKING, joints=["right_wrist_flexion", "right_elbow_flexion"])
    assert sel.joint_names == ("right_wrist_flexion", "right_elbow_flexion")


def test_every_ue_adl_column_but_the_scapula_has_a_map(robot):
    names = load_ue_adl(DRINKING, all_columns=True).joint_names
    kept = mapped_dofs(robot, names)
    assert kept == tuple(n for n in names if "scapula" not in n)
    assert len(set(load_joint_map_for(robot, kept).joints)) == 7
