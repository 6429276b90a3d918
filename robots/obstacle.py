"""A Cartesian obstacle around the hand as a coupling term of eq. 1, and the humanoid reaching around it.

:class:`SphereObstacle` is a sphere in the world. Inside an influence shell around it, the wrist frame is pushed
radially away by a Cartesian velocity f [m/s] whose magnitude rises smoothly from 0 at the shell's edge to
``strength_m_per_s`` at the surface (:func:`tfs.coupling.repulsion_profile`), and f is mapped into the driven
DOFs by the damped least-squares inverse of the hand's Jacobian (Pinocchio)::

    C = J^T (J J^T + lambda^2 I)^-1 f     [rad/s],   |C| <= |f| / (2 lambda) = strength / (2 lambda)

so the term stays bounded near singular postures, which is the input bound the input-to-state statement of
:mod:`proofs.coupling` needs (:attr:`SphereObstacle.bound_rad_per_s`). A constant C bends the plan by about
C / beta, i.e. the hand by about f / beta [m]. The term is evaluated on the realised angles once per control
period (:class:`robots.experiment.TFSPlanner` ``coupling=``). :func:`run_obstacle_experiment` runs the humanoid
with and without the obstacle and measures what the issue asks: the smallest clearance, joint- and torque-limit
respect, and the deviation from the unobstructed movement away from the obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots.control import DEFAULT_CONTROL, ControlSettings, SimulationResult, simulate
from robots.experiment import TFSPlanner
from robots.ik import canonical_limits, hand_frame_for, hand_position
from robots.joint_map import JointMap
from robots.models import Robot, RobotError
from tfs.coupling import repulsion_profile
from tfs.rejoin import DEFAULT_REJOIN_RATE_PER_S

__all__ = ["SphereObstacle", "ObstacleRun", "run_obstacle_experiment", "obstacle_on_path", "demo_obstacle",
           "DAMPING_M", "DEMO_OBSTACLE"]

DAMPING_M = 0.05
"""lambda of the Jacobian's damped inverse [m]: |C| <= strength / (2 lambda) whatever the posture."""


DEMO_OBSTACLE = {"at": 0.25, "offset_m": 0.02, "radius_m": 0.04, "influence_m": 0.05, "strength_m_per_s": 1.0}
"""The demo's sphere: on the unobstructed hand path at a quarter of its length (midway out on a drinking
movement), 2 cm beside it, 4 cm radius, acting within 5 cm of its surface with up to 1 m/s. Chosen by hand on
the bundled drinking trial (the first strength, 0.4 m/s, let the hand in by 2 cm), so that trial's figures are
not a held-out estimate."""


class SphereObstacle:
    """A sphere the hand keeps away from; ``obstacle(theta_R)`` is the coupling term C (n,) [rad/s].

    Parameters
    ----------
    robot : Robot
        The robot.
    joint_map : JointMap
        The driven DOFs (the model's, in its order).
    centre_m : array_like, shape (3,)
        The sphere's centre in the world [m].
    radius_m : float
        Its radius [m] (>= 0).
    influence_m : float
        Width of the shell in which the repulsion acts [m] (> 0).
    strength_m_per_s : float
        |f| at and inside the surface [m/s] (> 0).
    frame : str, optional
        The frame kept away (default the hand the DOFs move).
    q_base : array_like, shape (nq,), optional
        The joints outside the map (default the zero posture).
    """

    def __init__(self, robot: Robot, joint_map: JointMap, centre_m, radius_m: float, *, influence_m: float,
                 strength_m_per_s: float, frame: str | None = None, q_base=None) -> None:
        c = np.asarray(centre_m, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise RobotError(f"the obstacle centre must be 3 finite coordinates [m], got {centre_m!r}")
        for name, v, strict in (("radius_m", radius_m, False), ("influence_m", influence_m, True),
                                ("strength_m_per_s", strength_m_per_s, True)):
            if not math.isfinite(v) or v < 0 or (strict and v == 0):
                raise RobotError(f"obstacle {name} must be finite and {'> 0' if strict else '>= 0'}, got {v!r}")
        self.robot, self.joint_map = robot, joint_map
        self.centre_m, self.radius_m = c, float(radius_m)
        self.influence_m, self.strength_m_per_s = float(influence_m), float(strength_m_per_s)
        self.frame = frame or hand_frame_for(robot, joint_map.dofs)
        self._fid = robot.frame_id(self.frame)
        self._base = robot.neutral() if q_base is None else np.asarray(q_base, dtype=float)
        self._data = robot.model.createData()

    @property
    def bound_rad_per_s(self) -> float:
        """An upper bound of |C| over every posture [rad/s]: strength / (2 lambda)."""
        return self.strength_m_per_s / (2 * DAMPING_M)

    def clearance_m(self, theta) -> np.ndarray:
        """Distance of the frame from the sphere's surface for angles (..., n) [rad]; (...) [m], < 0 inside."""
        p = hand_position(self.robot, self.joint_map, theta, frame=self.frame, q_base=self._base)
        return np.linalg.norm(p - self.centre_m, axis=-1) - self.radius_m

    def __call__(self, theta_R) -> np.ndarray:
        """The coupling term at the realised angles ``theta_R`` (n,) [rad]: C (n,) [rad/s].

        Parameters
        ----------
        theta_R : array_like, shape (n,)
            Realised angles of the driven DOFs [rad].

        Returns
        -------
        ndarray, shape (n,)
            C [rad/s], 0 outside the influence shell.
        """
        model, data, jm = self.robot.model, self._data, self.joint_map
        q = jm.to_q(np.asarray(theta_R, dtype=float), self._base)
        pin.framesForwardKinematics(model, data, q)
        d = data.oMf[self._fid].translation - self.centre_m
        r = float(np.linalg.norm(d))
        prof = float(repulsion_profile(r - self.radius_m, self.influence_m))
        if prof == 0.0 or r == 0.0:
            return np.zeros(len(jm))
        f = self.strength_m_per_s * prof * d / r
        J = pin.computeFrameJacobian(model, data, q, self._fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        J = J[:, jm.index] * jm.sign
        return J.T @ np.linalg.solve(J @ J.T + DAMPING_M**2 * np.eye(3), f)


def obstacle_on_path(hand_path_m, *, at: float = 0.5, offset_m: float = 0.03) -> np.ndarray:
    """A sphere centre on a hand path: the point at fraction ``at`` of its length, moved ``offset_m`` sideways
    (perpendicular to the path there, towards the world's -Z, the body's midline).

    Parameters
    ----------
    hand_path_m : ndarray, shape (T, 3)
        The unobstructed hand path [m].
    at : float
        Where along it (0..1 of its arc length).
    offset_m : float
        Distance of the centre from the path [m].

    Returns
    -------
    ndarray, shape (3,)
        The centre [m].
    """
    P = np.asarray(hand_path_m, dtype=float)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    k = int(np.searchsorted(s, at * s[-1]))
    k = min(max(k, 1), len(P) - 2)
    tangent = P[k + 1] - P[k - 1]
    tangent /= np.linalg.norm(tangent)
    side = np.array([0.0, 0.0, -1.0])
    side -= side.dot(tangent) * tangent
    return P[k] + offset_m * side / np.linalg.norm(side)


@dataclass(frozen=True)
class ObstacleRun:
    """The humanoid performing a movement with and without an obstacle.

    Attributes
    ----------
    free : SimulationResult
        Without the coupling term.
    avoided : SimulationResult
        With it.
    clearance_free_m, clearance_avoided_m : ndarray, shape (K,)
        The hand's distance from the sphere's surface along each run (real angles) [m].
    bound_rad_per_s : float
        The bound on |C| (:attr:`SphereObstacle.bound_rad_per_s`).
    peak_coupling_rad_per_s : float
        The largest |C| met.
    within_joint_limits : bool
        Every driven joint within its URDF limits throughout the avoided run.
    peak_torque_ratio : float
        max |tau| / effort limit over the avoided run (<= 1: within the limits).
    deviation_away_rad : float
        Largest |avoided - free| of the real angles while the hand is outside the influence shell in both runs
        [rad]: how much the movement changed away from the obstacle (before it, and while it recovers after).
    deviation_away_m : float
        The same for the hand position [m].
    final_deviation_rad : float
        |avoided - free| at the end [rad].
    """

    free: SimulationResult
    avoided: SimulationResult
    clearance_free_m: np.ndarray
    clearance_avoided_m: np.ndarray
    bound_rad_per_s: float
    peak_coupling_rad_per_s: float
    within_joint_limits: bool
    peak_torque_ratio: float
    deviation_away_rad: float
    deviation_away_m: float
    final_deviation_rad: float


def run_obstacle_experiment(model, robot: Robot, joint_map: JointMap, obstacle_kw: dict, *,
                            control: ControlSettings = DEFAULT_CONTROL, settle_s: float = 1.0,
                            rejoin_rate_per_s: float | None = DEFAULT_REJOIN_RATE_PER_S) -> ObstacleRun:
    """Run ``model`` on the humanoid without and with a :class:`SphereObstacle` (keywords ``obstacle_kw``).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The movement.
    robot : Robot
        The robot.
    joint_map : JointMap
        Maps the model's DOFs.
    obstacle_kw : dict
        ``centre_m``, ``radius_m``, ``influence_m``, ``strength_m_per_s`` of the sphere.
    control : ControlSettings
        Rate, gains, limits.
    settle_s : float
        Time after the movement [s].
    rejoin_rate_per_s : float, optional
        As :class:`robots.experiment.TFSPlanner`.

    Returns
    -------
    ObstacleRun
        Both runs and the measures.
    """
    jm = joint_map.select(model.joint_names)
    q0 = jm.to_q(np.asarray(model.start, dtype=float), robot.neutral())
    obstacle = SphereObstacle(robot, jm, q_base=robot.neutral(), **obstacle_kw)
    peak = [0.0]

    def coupling(theta_R):
        c = obstacle(theta_R)
        peak[0] = max(peak[0], float(np.linalg.norm(c)))
        return c

    T = model.duration_s + settle_s
    runs = [simulate(robot, jm, TFSPlanner(model, rate_hz=control.rate_hz, rejoin_rate_per_s=rejoin_rate_per_s,
                                           coupling=c), duration_s=T, control=control, q0=q0)
            for c in (None, coupling)]
    free, avoided = runs
    cf, ca = obstacle.clearance_m(free.q_real), obstacle.clearance_m(avoided.q_real)
    lo, hi = canonical_limits(robot, jm)
    inside = bool(np.all((avoided.q_real >= lo - 1e-9) & (avoided.q_real <= hi + 1e-9)))
    away = (cf > obstacle.influence_m) & (ca > obstacle.influence_m)
    dq = np.max(np.abs(avoided.q_real - free.q_real), axis=1)
    dp = np.linalg.norm(hand_position(robot, jm, avoided.q_real) - hand_position(robot, jm, free.q_real), axis=1)
    sel = away
    ratio = float(np.max(avoided.saturation.peak_abs_tau_nm / avoided.saturation.limit_nm))
    return ObstacleRun(free=free, avoided=avoided, clearance_free_m=cf, clearance_avoided_m=ca,
                       bound_rad_per_s=obstacle.bound_rad_per_s, peak_coupling_rad_per_s=peak[0],
                       within_joint_limits=inside, peak_torque_ratio=ratio,
                       deviation_away_rad=float(dq[sel].max()) if sel.any() else 0.0,
                       deviation_away_m=float(dp[sel].max()) if sel.any() else 0.0,
                       final_deviation_rad=float(dq[-1]))


def demo_obstacle(model, robot: Robot, joint_map: JointMap, *, rate_hz: float = 100.0, **overrides) -> dict:
    """The keywords of :data:`DEMO_OBSTACLE`'s sphere for ``model`` (its centre from the unobstructed plan's hand
    path), for :func:`run_obstacle_experiment`; ``overrides`` replace any of :data:`DEMO_OBSTACLE`'s values.

    Parameters
    ----------
    model : tfs.model.MovementModel
        The movement.
    robot : Robot
        The robot.
    joint_map : JointMap
        Maps the model's DOFs.
    rate_hz : float
        The rate the plan's hand path is sampled at [Hz].
    **overrides
        Values replacing those of :data:`DEMO_OBSTACLE`.

    Returns
    -------
    dict
        ``centre_m``, ``radius_m``, ``influence_m``, ``strength_m_per_s``.
    """
    from robots.ik import hand_position
    from tfs.replay import replay

    cfg = {**DEMO_OBSTACLE, **overrides}
    jm = joint_map.select(model.joint_names)
    path = hand_position(robot, jm, replay(model, rate_hz=rate_hz).theta)
    return {"centre_m": obstacle_on_path(path, at=cfg["at"], offset_m=cfg["offset_m"]),
            "radius_m": cfg["radius_m"], "influence_m": cfg["influence_m"],
            "strength_m_per_s": cfg["strength_m_per_s"]}
