"""Cartesian goals: a hand target in the world turned into joint goals by inverse kinematics (paper §4).

:func:`solve_hand_ik` finds the angles of the driven DOFs (canonical coordinates, :class:`robots.joint_map.JointMap`)
that put a frame (the wrist, ``robot.hand_frames``) at a point of the world, by damped least squares with the
URDF's joint limits, the other joints held at ``q_base``::

    e = p* - p(theta),   J = dp/dtheta (Pinocchio, LOCAL_WORLD_ALIGNED),   dtheta = J^T (J J^T + lambda^2 I)^-1 e,
    theta <- clip(theta + dtheta, lower, upper)

started from ``theta0`` (a movement's learned goal: the solution stays near the learned posture). A target the
arm cannot reach leaves the iteration at the closest point it finds; :meth:`IKResult.require` turns that into a
one-line error naming the closest reachable point and the distance. :func:`hand_goal_model` re-goals a movement
model's final posture (:meth:`tfs.model.MovementModel.with_goals`: the final segment's pieces remapped, theta and
theta' continuous at every switch as before) so a learned reach goes to a new object position.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots.joint_map import JointMap
from robots.models import Robot, RobotError

__all__ = ["IKResult", "UnreachableTargetError", "DEFAULT_TOLERANCE_M", "solve_hand_ik", "hand_frame_for",
           "hand_position", "hand_goal_model", "canonical_limits"]

DEFAULT_TOLERANCE_M = 1e-5
"""A target is reached when the frame is within this distance of it [m] (0.01 mm)."""

DAMPING_M = 0.02
"""lambda of the damped least squares [m]: steps stay bounded (|dtheta| <= |e| / (2 lambda)) near singular
postures, and the iteration still converges quadratically-fast far from them."""


class UnreachableTargetError(RobotError):
    """The hand cannot reach the target within the joint limits (the message names the closest point)."""


@dataclass(frozen=True)
class IKResult:
    """The outcome of :func:`solve_hand_ik`.

    Attributes
    ----------
    theta : ndarray, shape (n,)
        Angles of the driven DOFs [rad] (canonical coordinates), within the joint limits.
    position_m : ndarray, shape (3,)
        Where the frame is at ``theta`` [m] (world).
    target_m : ndarray, shape (3,)
        The target [m].
    error_m : float
        |position - target| [m].
    iterations : int
        Iterations taken.
    reached : bool
        error_m <= the tolerance.
    wall_s : float
        Time taken [s].
    """

    theta: np.ndarray
    position_m: np.ndarray
    target_m: np.ndarray
    error_m: float
    iterations: int
    reached: bool
    wall_s: float

    def require(self, what: str = "the hand target") -> "IKResult":
        """This result if the target was reached, else :class:`UnreachableTargetError`.

        Parameters
        ----------
        what : str
            How the message names the target.

        Returns
        -------
        IKResult
            self.
        """
        if not self.reached:
            p, t = self.position_m, self.target_m
            raise UnreachableTargetError(
                f"{what} ({t[0]:.3f}, {t[1]:.3f}, {t[2]:.3f}) m is out of the arm's reach within its joint limits: "
                f"the closest reachable point is ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, {1000 * self.error_m:.1f} mm "
                "away; choose a target nearer the shoulder")
        return self


def hand_frame_for(robot: Robot, dofs) -> str:
    """The wrist frame that the DOFs move: the left one if every DOF is a left one, else the right one.

    Parameters
    ----------
    robot : Robot
        The robot (its ``hand_frames``).
    dofs : sequence of str
        Canonical DOF names.

    Returns
    -------
    str
        The frame name.
    """
    right, left = robot.hand_frames
    frame = left if dofs and all(str(d).startswith("left_") for d in dofs) else right
    if not frame:
        raise RobotError(f"robot {robot.name!r} has no known hand frame; name one with hand_frame=")
    return frame


def canonical_limits(robot: Robot, joint_map: JointMap) -> tuple[np.ndarray, np.ndarray]:
    """The URDF limits of the mapped joints in canonical coordinates, (lower, upper) [rad], shape (n,) each."""
    lo = robot.lower_limits[joint_map.index]
    hi = robot.upper_limits[joint_map.index]
    a = (lo - joint_map.offset_rad) * joint_map.sign
    b = (hi - joint_map.offset_rad) * joint_map.sign
    return np.minimum(a, b), np.maximum(a, b)


def _kinematics(robot: Robot, joint_map: JointMap, data, fid: int, theta, q_base):
    q = joint_map.to_q(theta, q_base)
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    J = pin.getFrameJacobian(robot.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    return data.oMf[fid].translation.copy(), J[:, joint_map.index] * joint_map.sign


def hand_position(robot: Robot, joint_map: JointMap, theta, *, frame: str | None = None, q_base=None) -> np.ndarray:
    """Forward kinematics: where ``frame`` is for the angles ``theta`` (..., n) [rad]; returns (..., 3) [m]."""
    fid = robot.frame_id(frame or hand_frame_for(robot, joint_map.dofs))
    th = np.asarray(theta, dtype=float)
    base = robot.neutral() if q_base is None else np.asarray(q_base, dtype=float)
    data = robot.model.createData()
    out = np.empty(th.shape[:-1] + (3,))
    for idx in np.ndindex(th.shape[:-1]):
        pin.framesForwardKinematics(robot.model, data, joint_map.to_q(th[idx], base))
        out[idx] = data.oMf[fid].translation
    return out


def solve_hand_ik(robot: Robot, joint_map: JointMap, target_m, theta0, *, frame: str | None = None, q_base=None,
                  tolerance_m: float = DEFAULT_TOLERANCE_M, max_iterations: int = 500) -> IKResult:
    """Angles of the driven DOFs that put ``frame`` at ``target_m``, within the joint limits (module docstring).

    Parameters
    ----------
    robot : Robot
        The robot, fixed at its root.
    joint_map : JointMap
        The DOFs the IK moves (e.g. a model's four arm DOFs).
    target_m : array_like, shape (3,)
        The target in the world [m].
    theta0 : array_like, shape (n,)
        The start of the iteration [rad] (a movement's learned goal).
    frame : str, optional
        The frame to place (default the hand the DOFs move, :func:`hand_frame_for`).
    q_base : array_like, shape (nq,), optional
        The joints outside the map (default the zero posture).
    tolerance_m : float
        Reached when within this distance [m].
    max_iterations : int
        At most this many iterations.

    Returns
    -------
    IKResult
        The angles, where the frame is, the error; ``reached`` False for a target out of reach (the closest
        point found).
    """
    t0 = time.perf_counter()
    target = np.asarray(target_m, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise RobotError(f"the hand target must be 3 finite coordinates [m], got {target_m!r}")
    if not (math.isfinite(tolerance_m) and tolerance_m > 0):
        raise RobotError(f"tolerance_m must be > 0 [m], got {tolerance_m!r}")
    fid = robot.frame_id(frame or hand_frame_for(robot, joint_map.dofs))
    base = robot.neutral() if q_base is None else np.asarray(q_base, dtype=float)
    lo, hi = canonical_limits(robot, joint_map)
    theta = np.clip(np.asarray(theta0, dtype=float), lo, hi)
    data = robot.model.createData()
    lam2 = DAMPING_M**2
    best = None
    it = 0
    for it in range(1, max_iterations + 1):
        p, J = _kinematics(robot, joint_map, data, fid, theta, base)
        e = target - p
        err = float(np.linalg.norm(e))
        if best is None or err < best[1]:
            best = (theta.copy(), err, p)
        if err <= tolerance_m:
            break
        step = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(3), e)
        new = np.clip(theta + step, lo, hi)
        if float(np.max(np.abs(new - theta))) < 1e-10:  # stuck at the limits or at the closest point
            break
        theta = new
    else:
        p, _ = _kinematics(robot, joint_map, data, fid, theta, base)
        err = float(np.linalg.norm(target - p))
        if err < best[1]:
            best = (theta.copy(), err, p)
    th, err, p = best
    return IKResult(theta=th, position_m=p, target_m=target, error_m=err, iterations=it,
                    reached=err <= tolerance_m, wall_s=time.perf_counter() - t0)


def hand_goal_model(model, robot: Robot, joint_map: JointMap, target_m, *, frame: str | None = None,
                    q_base=None, tolerance_m: float = DEFAULT_TOLERANCE_M):
    """The movement ``model`` re-goaled so that its final posture puts the hand at ``target_m``.

    The IK starts from the model's final goal and moves the DOFs of ``joint_map`` that the model has on the hand's
    side (``right_...`` for the right hand); the final segment's goals of those DOFs are replaced (:meth:`tfs.model.MovementModel.with_goals`).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The learned movement.
    robot : Robot
        The robot.
    joint_map : JointMap
        Maps the model's DOFs (at least those that move the hand).
    target_m : array_like, shape (3,)
        The hand target [m], world.
    frame : str, optional
        The frame (default the hand the DOFs move).
    q_base : array_like, shape (nq,), optional
        The joints outside the map (default the zero posture).
    tolerance_m : float
        The IK tolerance [m].

    Returns
    -------
    tuple
        ``(new_model, IKResult)``.

    Raises
    ------
    UnreachableTargetError
        A target out of reach (the closest reachable point and the distance in the message).
    """
    mapped = [d for d in model.joint_names if d in joint_map.dofs]
    frame = frame or hand_frame_for(robot, mapped)
    side = "left_" if frame == robot.hand_frames[1] else "right_" if frame == robot.hand_frames[0] else ""
    dofs = [d for d in mapped if d.startswith(side)]  # the hand's own side (a fixed pelvis: nothing else moves it)
    if not dofs:
        raise RobotError(f"the joint map of {robot.name!r} maps none of the model's DOFs that move {frame!r} "
                         f"(the model has {', '.join(model.joint_names)})")
    jm = joint_map.select(dofs)
    goal = np.array([model.goal[model.joint_names.index(d)] for d in dofs])
    res = solve_hand_ik(robot, jm, target_m, goal, frame=frame, q_base=q_base, tolerance_m=tolerance_m).require()
    return model.with_goals({d: float(v) for d, v in zip(dofs, res.theta)}), res
