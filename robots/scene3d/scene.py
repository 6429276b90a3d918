"""A run of the robot as a 3D animation: the robots drawn (a run each), the pushes as arrows, at a frame rate.

A run is a configuration trajectory ``q`` (K, nq) sampled at the control rate; the scene keeps one frame every
``1 / FRAME_RATE_HZ`` s (the nearest control period), which is smooth to the eye and keeps the page small: a
12 s run at 420 Hz has 5040 control periods and 301 frames. Every frame stores, per joint that carries a visual
and moves, its pose in the robot's root frame (position rounded to 0.1 mm, quaternion to 1e-4); joints that do
not move over the run are placed once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots.models import Robot, RobotError

from .visuals import RobotVisuals

__all__ = ["FRAME_RATE_HZ", "Actor", "Arrow", "Scene", "actor", "frame_indices", "push_arrow"]

FRAME_RATE_HZ = 25.0
"""Frames per second of the animations [Hz]."""
POSITION_DECIMALS = 4
"""Positions are rounded to 10^-4 m (0.1 mm)."""
QUATERNION_DECIMALS = 4
"""Quaternion components are rounded to 10^-4."""
STILL_TOLERANCE = 1e-6
"""A joint whose pose changes by less than this (m, and quaternion components) over the run is placed once."""
VISIBLE_MOTION = 0.005
"""A ghost (``moving_only``) draws the limbs whose pose changes by more than this over the run (5 mm, and about
0.6 deg as quaternion components): the joints the controller merely holds do not show in it."""
ARROW_M_PER_N = 0.005
"""Length of a push arrow per newton of force [m/N] (80 N: 0.4 m)."""


@dataclass(frozen=True, kw_only=True, eq=False)
class Actor:
    """One robot in a scene, performing one run.

    Attributes
    ----------
    key : str
        Scene path element (letters, digits, '_').
    label : str
        What it is, for the legend.
    visuals : RobotVisuals
        The robot's geometry.
    poses : dict of int to ndarray
        Joint index -> shape (F, 7) poses per frame in the root frame (x, y, z [m]; quaternion x, y, z, w), or
        shape (1, 7) for a joint that does not move.
    color : int
        RGB colour of its material (0xRRGGBB).
    opacity : float
        1 opaque, below 1 translucent (a ghost).
    offset_m : tuple of 3 floats
        Where its root stands in the scene (Z up) [m].
    moving_only : bool
        Draw only the visuals on joints that move visibly (:data:`VISIBLE_MOTION`; a ghost of the moving limbs).
    """

    key: str
    label: str
    visuals: RobotVisuals
    poses: dict
    color: int
    opacity: float = 1.0
    offset_m: tuple = (0.0, 0.0, 0.0)
    moving_only: bool = False

    def drawn_joints(self) -> tuple[int, ...]:
        """The joints whose visuals are drawn: every joint, or those that move visibly (``moving_only``).

        Returns
        -------
        tuple of int
            Joint indices, sorted.
        """
        return tuple(j for j, p in sorted(self.poses.items())
                     if not self.moving_only or np.max(np.abs(p - p[0])) > VISIBLE_MOTION)


@dataclass(frozen=True, kw_only=True, eq=False)
class Arrow:
    """An external force drawn as an arrow ending at the point it pushes, while it acts.

    Attributes
    ----------
    actor : str
        Key of the actor whose root frame the arrow is placed in.
    label : str
        What it is, for the legend.
    tip_m : ndarray, shape (F, 3)
        The point of application per frame, in the actor's root frame [m].
    direction : ndarray, shape (3,)
        Unit direction of the force in the root frame.
    length_m : float
        Drawn length [m] (:data:`ARROW_M_PER_N` per newton).
    active : ndarray of bool, shape (F,)
        Whether the force acts at each frame.
    """

    actor: str
    label: str
    tip_m: np.ndarray
    direction: np.ndarray
    length_m: float
    active: np.ndarray


@dataclass(frozen=True, kw_only=True, eq=False)
class Scene:
    """An animated 3D scene: robots performing runs, forces as arrows, at ``fps`` frames per second.

    Attributes
    ----------
    title : str
        Shown above the viewer.
    fps : float
        Frames per second [Hz].
    n_frames : int
        Number of frames (frame i is at i / fps s).
    actors : tuple of Actor
        The robots.
    arrows : tuple of Arrow
        The forces.
    """

    title: str
    fps: float
    n_frames: int
    actors: tuple[Actor, ...]
    arrows: tuple[Arrow, ...] = ()

    @property
    def duration_s(self) -> float:
        """Time of the last frame [s]."""
        return (self.n_frames - 1) / self.fps


def frame_indices(n_samples: int, rate_hz: float, fps: float = FRAME_RATE_HZ) -> np.ndarray:
    """The control periods shown: the nearest to each frame time i / fps, over the run's samples.

    Parameters
    ----------
    n_samples : int
        Samples of the run (at ``rate_hz``).
    rate_hz : float
        Sample rate of the run [Hz].
    fps : float
        Frame rate of the animation [Hz].

    Returns
    -------
    ndarray of int, shape (F,)
        Sample index of each frame, F = floor((n_samples - 1) / rate_hz * fps) + 1.
    """
    if n_samples < 1 or not rate_hz > 0 or not fps > 0:
        raise RobotError(f"a run to animate needs samples and positive rates, got {n_samples} samples at "
                         f"{rate_hz!r} Hz, {fps!r} frames per second")
    n_frames = int(np.floor((n_samples - 1) / rate_hz * fps + 1e-9)) + 1
    return np.minimum(np.rint(np.arange(n_frames) * rate_hz / fps).astype(int), n_samples - 1)


def _quaternions(rotations: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w) of rotation matrices (F, 3, 3), signs kept continuous along F."""
    out = np.array([pin.Quaternion(np.asarray(r)).coeffs() for r in rotations])  # Eigen order x, y, z, w
    for i in range(1, len(out)):
        if np.dot(out[i], out[i - 1]) < 0:
            out[i] = -out[i]
    return out


def actor(key: str, label: str, visuals: RobotVisuals, q, *, rate_hz: float, n_frames: int | None = None,
          fps: float = FRAME_RATE_HZ, color: int = 0xD8C8B0, opacity: float = 1.0, offset_m=(0.0, 0.0, 0.0),
          moving_only: bool = False) -> Actor:
    """The robot performing the configuration trajectory ``q``, sampled at the scene's frame rate.

    Parameters
    ----------
    key, label : str
        Scene path element and legend text.
    visuals : RobotVisuals
        The robot's geometry.
    q : array-like, shape (K, nq)
        Configurations at ``rate_hz`` [rad].
    rate_hz : float
        Rate of ``q`` [Hz].
    n_frames : int, optional
        Frames of the scene (default: those of ``q``); a shorter run holds its last configuration.
    fps : float
        Frame rate [Hz].
    color : int
        RGB colour (0xRRGGBB).
    opacity : float
        In (0, 1]; below 1 a translucent ghost.
    offset_m : tuple of 3 floats
        Where the root stands in the scene [m].
    moving_only : bool
        Draw only the limbs that move.

    Returns
    -------
    Actor
        Its joint poses per frame.
    """
    robot = visuals.robot
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.nq or q.shape[0] == 0 or not np.all(np.isfinite(q)):
        raise RobotError(f"{label}: expected finite configurations of shape (K, {robot.nq}) for robot "
                         f"{robot.name!r}, got shape {q.shape}")
    if not key.replace("_", "").isalnum():
        raise RobotError(f"actor key {key!r}: letters, digits and '_' only")
    idx = frame_indices(q.shape[0], rate_hz, fps)
    if n_frames is not None:
        idx = np.concatenate([idx, np.full(max(0, n_frames - idx.size), idx[-1])])[:n_frames]
    data = robot.model.createData()
    joints = visuals.joints
    rot = {j: np.empty((idx.size, 3, 3)) for j in joints}
    pos = {j: np.empty((idx.size, 3)) for j in joints}
    for f, k in enumerate(idx):
        pin.forwardKinematics(robot.model, data, q[k])
        for j in joints:
            rot[j][f] = data.oMi[j].rotation
            pos[j][f] = data.oMi[j].translation
    poses = {}
    for j in joints:
        pose = np.hstack([np.round(pos[j], POSITION_DECIMALS), np.round(_quaternions(rot[j]), QUATERNION_DECIMALS)])
        still = np.max(np.abs(pose - pose[0])) <= STILL_TOLERANCE
        poses[j] = pose[:1] if still else pose
    return Actor(key=key, label=label, visuals=visuals, poses=poses, color=int(color), opacity=float(opacity),
                 offset_m=tuple(float(x) for x in offset_m), moving_only=moving_only)


def push_arrow(actor_key: str, robot: Robot, push, q, *, rate_hz: float, n_frames: int,
               fps: float = FRAME_RATE_HZ) -> Arrow:
    """The push ``push`` (a :class:`robots.control.Push`) on the robot performing ``q``, as an arrow.

    Parameters
    ----------
    actor_key : str
        The actor the push acts on.
    robot : Robot
        Its robot.
    push : robots.control.Push
        The force (world frame = the robot's root frame, fixed base), its frame and window.
    q : array-like, shape (K, nq)
        The pushed run's configurations at ``rate_hz`` [rad].
    rate_hz : float
        Rate of ``q`` [Hz].
    n_frames : int
        Frames of the scene.
    fps : float
        Frame rate [Hz].

    Returns
    -------
    Arrow
        Its point of application per frame and whether it acts.
    """
    q = np.asarray(q, dtype=float)
    fid = robot.frame_id(push.frame)
    idx = frame_indices(q.shape[0], rate_hz, fps)
    idx = np.concatenate([idx, np.full(max(0, n_frames - idx.size), idx[-1])])[:n_frames]
    data = robot.model.createData()
    tips = np.empty((idx.size, 3))
    for f, k in enumerate(idx):
        pin.framesForwardKinematics(robot.model, data, q[k])
        tips[f] = data.oMf[fid].translation
    force = np.asarray(push.force_n, dtype=float)
    magnitude = float(np.linalg.norm(force))
    t = idx / rate_hz
    return Arrow(actor=actor_key, label=f"{magnitude:g} N on {push.frame}, {push.t_start_s:g}-{push.t_end_s:g} s",
                 tip_m=np.round(tips, POSITION_DECIMALS), direction=force / magnitude,
                 length_m=ARROW_M_PER_N * magnitude, active=(t >= push.t_start_s) & (t < push.t_end_s))
