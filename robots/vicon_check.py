"""Forward-kinematics check of a joint map against recorded joint positions (UI-PRMD Vicon).

A joint map says which recorded angle drives which URDF joint, with a sign and an offset. Whether it is right
is a question of geometry: set the robot's joints from the recorded angles, compute where its shoulders,
elbows, wrists, hips, knees and ankles are (Pinocchio forward kinematics) and compare with where the motion
capture put them (``mMM_sSS_eEE_positions.txt.gz``: 39 points x (X, Y, Z) mm per frame).

The comparison, per file:

1. **Segment-length scaling.** The robot's upper arms, forearms, thighs and shanks (per side) are scaled to the
   recorded mean distances shoulder-elbow, elbow-wrist, hip-knee, knee-ankle; the shoulder and hip widths and
   the pelvis-to-shoulder height to the recorded ones (a copy of the Pinocchio model with scaled joint
   placements). Lengths do not depend on the angles, so this does not hide a wrong map.
2. **Rigid alignment, per frame.** The robot is fixed at the pelvis and the subject is not (a squat lowers the
   pelvis), so each frame's robot landmarks are aligned to the recorded ones by the best rotation and
   translation (Kabsch) over all landmarks. This absorbs a common rotation of the whole body, so an error of the
   root (pelvis) orientation is not measured; every joint between two landmarks is.
3. **Error** per landmark and frame: the distance [m] after alignment.

The positions file's points are **not** in the angle files' joint order (the dataset README says they are):
the order below was read from the data (which points move in the one-arm and one-leg exercises, the distances
between points, their heights): see ``docs/measurements/robots.md``.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.joint_map import JointMap
from robots.models import Robot, RobotError

__all__ = ["HUMAN_LANDMARK_JOINTS", "VICON_POSITION_POINTS", "LandmarkErrors", "aligned_errors_m", "landmark_errors",
           "load_vicon_positions", "recorded_landmarks", "robot_landmarks", "scaled_robot"]

VICON_POSITION_POINTS: dict[str, int] = {
    "right_shoulder": 16, "right_elbow": 18, "right_wrist": 20,
    "left_shoulder": 9, "left_elbow": 11, "left_wrist": 13,
    "right_hip": 24, "right_knee": 34, "right_ankle": 36,
    "left_hip": 23, "left_knee": 28, "left_ankle": 30,
}
"""Landmark -> 0-based point of a UI-PRMD Vicon positions file (each point: columns 3k, 3k+1, 3k+2 = X, Y, Z mm;
Z up, +Y to the subject's left). Measured from the files of s01 (module docstring)."""

HUMAN_LANDMARK_JOINTS: dict[str, str] = {
    f"{side}_{name}": f"{side}_{joint}"
    for side in ("right", "left")
    for name, joint in (("shoulder", "shoulder_Z"), ("elbow", "elbow_Z"), ("wrist", "wrist_Z"),
                        ("hip", "hip_Z"), ("knee", "knee_Z"), ("ankle", "ankle_Z"))
}
"""Landmark -> the human.urdf joint whose origin is that landmark."""

_SEGMENTS = (("shoulder", "elbow", "elbow_Z"), ("elbow", "wrist", "wrist_Z"), ("hip", "knee", "knee_Z"),
             ("knee", "ankle", "ankle_Z"))


def load_vicon_positions(path) -> np.ndarray:
    """Read a UI-PRMD Vicon positions file.

    Parameters
    ----------
    path : path-like
        ``mMM_sSS_eEE_positions.txt[.gz]``: comma-separated, no header, 117 columns [mm].

    Returns
    -------
    ndarray, shape (n_frames, 39, 3)
        Positions [m].

    Raises
    ------
    RobotError
        Missing file, not numbers, or not 117 columns.
    """
    p = Path(path)
    try:
        opener = gzip.open if p.suffix == ".gz" else open
        with opener(p, "rt") as fh:
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except FileNotFoundError:
        raise RobotError(f"{p}: positions file not found") from None
    except (ValueError, OSError, EOFError) as exc:
        raise RobotError(f"{p}: not a UI-PRMD positions file (comma-separated numbers): {exc}") from None
    if data.shape[1] != 117:
        raise RobotError(f"{p}: {data.shape[1]} columns; a UI-PRMD Vicon positions file has 117 (39 points x X, Y, Z mm)")
    return data.reshape(-1, 39, 3) / 1000.0


def scaled_robot(robot: Robot, positions: np.ndarray) -> pin.Model:
    """A copy of ``robot.model`` with its segments scaled to the recorded lengths (module docstring, step 1).

    Parameters
    ----------
    robot : Robot
        human.urdf (the joints of :data:`HUMAN_LANDMARK_JOINTS` must exist).
    positions : ndarray, shape (n_frames, 39, 3)
        From :func:`load_vicon_positions` [m].

    Returns
    -------
    pinocchio.Model
        The scaled model (same joints, same inertias).
    """
    model = pin.Model(robot.model)

    def dist(a, b):
        return float(np.median(np.linalg.norm(recorded_landmarks(positions, [a])[:, 0] - recorded_landmarks(positions, [b])[:, 0], axis=1)))

    for side in ("right", "left"):
        for a, b, joint in _SEGMENTS:
            j = model.getJointId(f"{side}_{joint}")
            t = model.jointPlacements[j].translation
            model.jointPlacements[j].translation = t * dist(f"{side}_{a}", f"{side}_{b}") / np.linalg.norm(t)
    # widths (ISB Z) and the pelvis-to-shoulder height (ISB Y)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pos = {n: data.oMi[model.getJointId(j)].translation.copy() for n, j in HUMAN_LANDMARK_JOINTS.items()}
    for name, joints in (("shoulder", ("right_shoulder_Z", "left_shoulder_Z")), ("hip", ("right_hip_Z", "left_hip_Z"))):
        ratio = dist(f"right_{name}", f"left_{name}") / np.linalg.norm(pos[f"right_{name}"] - pos[f"left_{name}"])
        for joint in joints:
            j = model.getJointId(joint)
            t = model.jointPlacements[j].translation.copy()
            t[2] *= ratio
            model.jointPlacements[j].translation = t
    mid = lambda d, n: 0.5 * (d[f"right_{n}"] + d[f"left_{n}"])  # noqa: E731
    rec = {n: recorded_landmarks(positions, [n])[:, 0] for n in HUMAN_LANDMARK_JOINTS}
    height_rec = float(np.median(np.linalg.norm(mid(rec, "shoulder") - mid(rec, "hip"), axis=1)))
    height_robot = float(np.linalg.norm(mid(pos, "shoulder") - mid(pos, "hip")))
    j = model.getJointId("middle_thoracic_Z")
    model.jointPlacements[j].translation = model.jointPlacements[j].translation + np.array(
        [0.0, height_rec - height_robot, 0.0])
    return model


def robot_landmarks(model: pin.Model, q: np.ndarray, names) -> np.ndarray:
    """Positions of the landmarks' joints (:data:`HUMAN_LANDMARK_JOINTS`) for each configuration.

    Parameters
    ----------
    model : pinocchio.Model
        The (scaled) human model.
    q : ndarray, shape (n_frames, nq)
        Configurations [rad].
    names : sequence of str
        Landmarks.

    Returns
    -------
    ndarray, shape (n_frames, len(names), 3)
        World positions [m] (ISB axes: Y up).
    """
    data = model.createData()
    ids = [model.getJointId(HUMAN_LANDMARK_JOINTS[n]) for n in names]
    out = np.empty((q.shape[0], len(ids), 3))
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        for i, j in enumerate(ids):
            out[k, i] = data.oMi[j].translation
    return out


def _kabsch_align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotate and translate each frame of ``a`` (n, L, 3) onto ``b`` (least squares); returns the moved ``a``."""
    ca, cb = a.mean(axis=1, keepdims=True), b.mean(axis=1, keepdims=True)
    h = np.einsum("nli,nlj->nij", a - ca, b - cb)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("nij,njk->nik", u, vt)))
    fix = np.ones((a.shape[0], 3))
    fix[:, 2] = d
    rot = np.einsum("nij,nj,njk->nik", u, fix, vt)  # a_centred @ rot ~ b_centred
    return np.einsum("nli,nij->nlj", a - ca, rot) + cb


@dataclass(frozen=True, kw_only=True, eq=False)
class LandmarkErrors:
    """Joint-position errors of one file: forward kinematics of the mapped angles against the recorded positions.

    Attributes
    ----------
    landmarks : tuple of str
        The compared landmarks (:data:`VICON_POSITION_POINTS`).
    error_m : ndarray, shape (n_frames, n_landmarks)
        Distance after scaling and per-frame rigid alignment [m].
    """

    landmarks: tuple[str, ...]
    error_m: np.ndarray

    def summary_mm(self) -> dict:
        """Per landmark ``{"median": mm, "worst": mm}`` over the frames."""
        return {n: {"median": float(1000 * np.median(self.error_m[:, i])), "worst": float(1000 * self.error_m[:, i].max())}
                for i, n in enumerate(self.landmarks)}


def landmark_errors(robot: Robot, joint_map: JointMap, angles_rad, positions_m, *, landmarks=None,
                    q_base=None) -> LandmarkErrors:
    """Forward kinematics of the mapped recorded angles against the recorded joint positions (module docstring).

    Parameters
    ----------
    robot : Robot
        human.urdf.
    joint_map : JointMap
        Recorded DOF -> URDF joint; its DOFs are the columns of ``angles_rad``.
    angles_rad : array-like, shape (n_frames, len(joint_map))
        Recorded angles [rad], in the map's DOF order.
    positions_m : ndarray, shape (n_frames, 39, 3)
        The same frames' recorded positions (:func:`load_vicon_positions`) [m].
    landmarks : sequence of str, optional
        Default: every landmark of :data:`VICON_POSITION_POINTS`.
    q_base : array-like, shape (nq,), optional
        Angles of the joints outside the map (default zeros).

    Returns
    -------
    LandmarkErrors

    Raises
    ------
    RobotError
        Frame counts that differ, or a landmark not known.
    """
    names = tuple(VICON_POSITION_POINTS if landmarks is None else landmarks)
    unknown = [n for n in names if n not in VICON_POSITION_POINTS]
    if unknown:
        raise RobotError(f"unknown landmark(s) {unknown}; known: {sorted(VICON_POSITION_POINTS)}")
    angles = np.asarray(angles_rad, dtype=float)
    positions = np.asarray(positions_m, dtype=float)
    if angles.shape[0] != positions.shape[0]:
        raise RobotError(f"{angles.shape[0]} frames of angles but {positions.shape[0]} frames of positions; "
                         "pass the same frames of the same recording")
    model = scaled_robot(robot, positions)
    q = joint_map.to_q(angles, q_base)
    error = aligned_errors_m(robot_landmarks(model, q, names), recorded_landmarks(positions, names))
    return LandmarkErrors(landmarks=names, error_m=error)


def recorded_landmarks(positions_m: np.ndarray, names) -> np.ndarray:
    """The recorded positions of the named landmarks, shape (n_frames, len(names), 3) [m]."""
    return np.asarray(positions_m)[:, [VICON_POSITION_POINTS[n] for n in names]]


def aligned_errors_m(robot_points: np.ndarray, recorded_points: np.ndarray) -> np.ndarray:
    """Distances between robot and recorded landmarks after the per-frame rigid alignment (module docstring).

    Parameters
    ----------
    robot_points : ndarray, shape (n_frames, n_landmarks, 3)
        From :func:`robot_landmarks` (ISB axes) [m].
    recorded_points : ndarray, shape (n_frames, n_landmarks, 3)
        From :func:`recorded_landmarks` [m].

    Returns
    -------
    ndarray, shape (n_frames, n_landmarks)
        [m].
    """
    # the robot's ISB axes (X anterior, Y up, Z right) -> the recording's (Z up, +Y left): a proper rotation, so
    # that the alignment never needs a reflection
    isb_to_rec = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    moved = _kabsch_align(robot_points @ isb_to_rec, recorded_points)
    return np.linalg.norm(moved - recorded_points, axis=-1)
