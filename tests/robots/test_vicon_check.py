"""The whole-body joint map of the UI-PRMD Vicon columns: forward kinematics against the bundled Vicon joint
positions, the unmapped-joint message, and the shoulder armature that removes the gimbal-lock singularity."""

import numpy as np
import pinocchio as pin
import pytest

from robots.joint_map import JOINT_MAP_DIR, UnmappedJointsError, joint_map_from_dict, load_joint_map, load_joint_map_for
from robots.models import load_robot
from robots.vicon_check import VICON_POSITION_POINTS, landmark_errors, load_vicon_positions
from tfs.datasets import bundled, load_ui_prmd

POSITIONS = JOINT_MAP_DIR.parent / "vicon" / "m07_s01_e01_positions.txt.gz"
VICON_MAP = JOINT_MAP_DIR / "human" / "ui_prmd_vicon.json"
RIGHT_ARM = ("right_elbow", "right_wrist")


@pytest.fixture(scope="module")
def human():
    return load_robot("human")


@pytest.fixture(scope="module")
def m07(human):
    jm = load_joint_map(human, path=VICON_MAP)
    rec = load_ui_prmd(bundled("m07_s01_e01_angles.txt.gz"), joints=jm.dofs)
    return jm, rec.angles_rad, load_vicon_positions(POSITIONS)


def _right_arm_median_mm(human, jm, angles, positions):
    """Median error of the right elbow and wrist [mm], every landmark aligned."""
    err = landmark_errors(human, jm, angles, positions)
    return 1000 * np.median(err.error_m[:, [err.landmarks.index(n) for n in RIGHT_ARM]])


def test_positions_file_is_read_in_metres_with_the_angles_frames(m07):
    jm, angles, positions = m07
    assert positions.shape == (angles.shape[0], 39, 3)
    # the subject stands: the head is highest, the ankles lowest (Z up, metres)
    z = positions[0, :, 2]
    assert z[VICON_POSITION_POINTS["right_ankle"]] < 0.2 < z[VICON_POSITION_POINTS["right_knee"]] < 0.7
    assert z.max() > 1.5


# measured on this file (docs/measurements/robots.md): flipping right_shoulder.Y (-> right_shoulder_X) lowers the
# elbow/wrist error from 84 to 74 mm, so its sign, chosen on the e02 files of all ten exercises, is not confirmed here
UNCONFIRMED_ON_M07 = {"right_shoulder.Y"}


def test_every_moving_sign_is_checked_by_forward_kinematics(human, m07):
    """Flipping the sign of a mapped angle that moves by 20 deg or more in the file (about its mean, so the mean
    posture is kept) moves the forward kinematics away from the recorded elbow and wrist, except the DOFs listed
    as not confirmed on this file (for which the flip is better: the check can fail, and does)."""
    jm, angles, positions = m07
    base = _right_arm_median_mm(human, jm, angles, positions)
    moving = [k for k in range(len(jm)) if np.ptp(angles[:, k]) >= np.deg2rad(20.0)]
    assert {jm.dofs[k] for k in moving} >= {"right_shoulder.X", "right_clavicle.Y"} | UNCONFIRMED_ON_M07
    for k in moving:
        flipped = angles.copy()
        flipped[:, k] = 2 * angles[:, k].mean() - angles[:, k]
        worse = _right_arm_median_mm(human, jm, flipped, positions)
        if jm.dofs[k] in UNCONFIRMED_ON_M07:
            assert worse < base, f"{jm.dofs[k]} is now confirmed ({worse:.1f} vs {base:.1f} mm): update the docs"
        else:
            assert worse > base + 5.0, f"{jm.dofs[k]}: flipping the sign does not make the fit worse ({worse:.1f} vs {base:.1f} mm)"


def test_mapped_arm_is_closer_to_the_positions_than_the_resting_arm(human, m07):
    """The mapped angles explain the abduction: holding the arm at its first-frame posture instead is far worse."""
    jm, angles, positions = m07
    base = _right_arm_median_mm(human, jm, angles, positions)
    frozen = np.broadcast_to(angles[:1], angles.shape)
    assert base < 0.5 * _right_arm_median_mm(human, jm, frozen, positions)


def test_landmark_errors_refuses_mismatched_frames(human, m07):
    jm, angles, positions = m07
    with pytest.raises(ValueError, match="frames of angles but"):
        landmark_errors(human, jm, angles[:-1], positions)


def test_unmapped_joints_are_named_before_running(human):
    with pytest.raises(UnmappedJointsError, match=r"2 of the 3 recorded joints have no map on robot 'human': "
                                                  r"head\.Y, left_toe\.X"):
        load_joint_map_for(human, ["right_shoulder.Y", "head.Y", "left_toe.X"])
    # the canonical arm DOFs and the Vicon columns come from different map files
    jm = load_joint_map_for(human, ["right_elbow_flexion", "left_femur.Y"])
    assert jm.joints == ("right_elbow_Z", "left_hip_Z")


def test_shoulder_armature_removes_the_gimbal_lock_singularity(human):
    """At 90 deg abduction the first and last shoulder axes align; with massless links between them the
    joint-space inertia is singular (forward dynamics: NaN). The armature keeps it invertible, and RNEA and ABA
    agree with it."""
    q = human.neutral()
    q[human.joint_index("right_shoulder_X")] = np.pi / 2
    model = human.model
    data = model.createData()
    assert np.linalg.cond(pin.crba(model, data, q)) < 1e6
    bare = pin.Model(model)
    bare.armature[:] = 0.0
    assert np.linalg.cond(pin.crba(bare, bare.createData(), q)) > 1e12
    a = np.linspace(-1.0, 1.0, model.nv)
    tau = pin.rnea(model, data, q, np.zeros(model.nv), a)
    assert np.allclose(pin.aba(model, data, q, np.zeros(model.nv), tau), a, atol=1e-9)


def test_map_from_dict_rejects_a_joint_driven_twice(human):
    with pytest.raises(ValueError, match="more than one DOF"):
        joint_map_from_dict(human, {"a": {"joint": "right_elbow_Z"}, "b": {"joint": "right_elbow_Z"}})


def test_the_m07_arm_passes_the_gimbal_lock_without_diverging(human):
    """The bundled m07 arm model (canonical DOFs: abduction -> right_shoulder_X) abducts through 90 deg; before the
    armature the plant diverged at 0.40 s."""
    import warnings

    from robots.whole_body import perform_whole_body
    from tfs.model import fit_model

    model = fit_model(load_ui_prmd(bundled("m07_s01_e01_angles.txt.gz")))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # saturation is not what this test checks
        run = perform_whole_body(model, human, settle_s=0.2)
    abduction = run.result.q[:, human.joint_index("right_shoulder_X")]
    assert abduction.min() < np.pi / 2 < abduction.max()
    assert run.non_finite == 0
