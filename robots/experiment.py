"""The paper's perturbation experiment (§3.4, Figure 6): the TFS drives a humanoid, a push bends the plan.

Three closed-loop runs of the same movement model on the same robot:

* ``free``   — the TFS plan with theta_R fed back, no push;
* ``pushed`` — the same with the push (e.g. 80 N downward on the wrist from 5.0 to 7.5 s): the plan adapts;
* ``indexed`` — the unperturbed plan replayed as a time-indexed reference (no feedback) under the same push,
  the comparison the paper makes: a time-indexed plan does not wait for the arm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from tfs.plan_sample import PlanSample

from .control import DEFAULT_CONTROL, ControlSettings, Push, SimulationResult, TimeIndexedPlanner, simulate
from .joint_map import JointMap
from .models import Robot

__all__ = ["PushExperiment", "TFSPlanner", "run_push_experiment", "run_model_experiment",
           "PAPER_PUSH", "parse_push"]

RECOVERY_TOLERANCE_RAD = np.deg2rad(1.0)


def PAPER_PUSH(frame: str) -> Push:
    """The paper's push: 80 N downward on ``frame`` from t = 5.0 s to 7.5 s (down = -Y on human.urdf)."""
    return Push(frame=frame, force_n=(0.0, -80.0, 0.0), t_start_s=5.0, t_end_s=7.5)


def parse_push(text: str) -> Push:
    """A push from ``FRAME:NEWTONS:DIRECTION:T0-T1``, e.g. ``right_wrist:80:-y:5.0-7.5``.

    Parameters
    ----------
    text : str
        DIRECTION is an axis of the world frame with a sign (``x``, ``-y``, ``+z``) or a vector ``1,0,-1``
        (normalised); NEWTONS is the magnitude [N]; T0-T1 the window [s].

    Returns
    -------
    Push
        The push (its frame is checked against a robot only when it is simulated).

    Raises
    ------
    ValueError
        When the text does not have that form.
    """
    parts = text.split(":")
    if len(parts) != 4:
        raise ValueError(f"push {text!r}: expected FRAME:NEWTONS:DIRECTION:T0-T1, e.g. right_wrist:80:-y:5.0-7.5")
    frame, newtons, direction, window = parts
    try:
        magnitude = float(newtons)
    except ValueError:
        raise ValueError(f"push {text!r}: NEWTONS must be a number, got {newtons!r}") from None
    axes = {"x": 0, "y": 1, "z": 2}
    d = direction.strip().lower()
    if d.lstrip("+-") in axes:
        vec = np.zeros(3)
        vec[axes[d.lstrip("+-")]] = -1.0 if d.startswith("-") else 1.0
    else:
        try:
            vec = np.array([float(c) for c in d.split(",")])
        except ValueError:
            vec = np.zeros(0)
        if vec.shape != (3,) or not np.all(np.isfinite(vec)) or not np.linalg.norm(vec) > 0:
            raise ValueError(f"push {text!r}: DIRECTION must be an axis like -y or a vector like 0,-1,0")
        vec = vec / np.linalg.norm(vec)
    try:
        t0, t1 = (float(v) for v in window.split("-", 1)) if not window.startswith("-") else (None, None)
    except ValueError:
        t0 = t1 = None
    if t0 is None or not (0 <= t0 < t1):
        raise ValueError(f"push {text!r}: the window must be T0-T1 with 0 <= T0 < T1 [s], got {window!r}")
    return Push(frame=frame, force_n=tuple(magnitude * vec), t_start_s=t0, t_end_s=t1)


class TFSPlanner:
    """A movement model's TFS plan as a controller reference (a :class:`robots.control.PlanSource`): theta_R,
    the realised joint angles, fed back.

    The feed-forward acceleration handed to the controller is the plan's mean acceleration over the period,

    .. math:: \\ddot\\theta_k = (\\dot\\theta_{k+1} - \\dot\\theta_k) f,

    not the field evaluated at the end of the period: under a push the primitives of a small sub-goal get very
    stiff (the gain grows with :math:`x^2 / (G^2 + \\varepsilon)`), and the pointwise theta'' of the discrete
    solution then amplifies round-off by the stiffness, while the mean over the period is what a torque held over
    the period can realise and stays as smooth as theta' (L-stable ROS2). Measurements:
    ``docs/measurements/robots.md``.

    Parameters
    ----------
    model : tfs.model.MovementModel
        The fitted model.
    rate_hz : float
        Control rate [Hz]; the plan is sampled once per period.
    policy : str
        Sub-goal policy, ``'timed'`` or ``'triggered'`` (:class:`tfs.replay.Planner`).
    """

    def __init__(self, model, *, rate_hz: float, policy: str = "timed") -> None:
        from tfs.replay import Planner

        self._planner = Planner(model, rate_hz=rate_hz, policy=policy)
        self.rate_hz = self._planner.rate_hz
        self._theta_dot = self._planner.theta_dot

    def reset(self, theta_R0) -> None:
        """Restart the plan at the model's start (``theta_R0`` is not used: the plan starts at rest)."""
        self._planner.reset()
        self._theta_dot = self._planner.theta_dot

    def step(self, theta_R):
        """One control period: the plan fed ``theta_R`` [rad], as a :class:`tfs.plan_sample.PlanSample`."""
        s = self._planner.step(theta_R)
        theta_ddot = (s.theta_dot - self._theta_dot) * self.rate_hz
        self._theta_dot = s.theta_dot
        return PlanSample(theta=s.theta, theta_dot=s.theta_dot, theta_ddot=theta_ddot)


@dataclass(frozen=True)
class PushExperiment:
    """The runs of one push experiment.

    Parameters
    ----------
    free : SimulationResult
        The TFS plan with theta_R fed back, no push.
    pushed : SimulationResult
        The same under the pushes.
    indexed : SimulationResult or None
        The unperturbed plan replayed time-indexed under the pushes (None when not run).
    pushes : tuple of Push
        The pushes.
    """

    free: SimulationResult
    pushed: SimulationResult
    indexed: SimulationResult | None
    pushes: tuple[Push, ...]

    @property
    def tracking_rms_rad(self) -> np.ndarray:
        """Per driven DOF, RMS of real - planned in the unperturbed run [rad]."""
        return np.sqrt(np.mean(self.free.tracking_error**2, axis=0))

    @property
    def release_s(self) -> float:
        """The end of the last push [s]."""
        return max(p.t_end_s for p in self.pushes)

    def recovery_time_s(self, tol_rad: float = RECOVERY_TOLERANCE_RAD) -> float:
        """Time after the last release until every DOF stays within ``tol_rad`` of the unperturbed run."""
        t = self.pushed.time_s
        dev = np.max(np.abs(self.pushed.q_real - self.free.q_real), axis=1)
        after = t >= self.release_s
        outside = np.flatnonzero(after & (dev > tol_rad))
        if outside.size == 0:
            return 0.0
        last = outside[-1]
        if last == t.size - 1:
            return float("inf")
        return float(t[last + 1] - self.release_s)

    @property
    def plan_bend_rad(self) -> float:
        """Largest |plan with push - plan without| during the push [rad]: > 0 means the plan adapted."""
        t = self.pushed.time_s
        inside = np.zeros(t.size, bool)
        for p in self.pushes:
            inside |= (t >= p.t_start_s) & (t < p.t_end_s)
        return float(np.max(np.abs(self.pushed.q_desired[inside] - self.free.q_desired[inside]))) if inside.any() \
            else 0.0

    def peak_torque_ratio(self) -> float:
        """max |tau| / effort limit over every joint of both runs (<= 1: within the URDF's limits)."""
        return max(float(np.max(r.saturation.peak_abs_tau_nm / r.saturation.limit_nm))
                   for r in (self.free, self.pushed))


def run_push_experiment(robot: Robot, joint_map: JointMap, make_planner: Callable[[], object], *,
                        duration_s: float, pushes: tuple[Push, ...], control: ControlSettings = DEFAULT_CONTROL,
                        q0=None, with_indexed: bool = True, progress=None) -> PushExperiment:
    """Run the free, pushed and (optionally) time-indexed runs of one movement.

    Parameters
    ----------
    robot : Robot
        The robot, fixed at its root.
    joint_map : JointMap
        The driven DOFs.
    make_planner : callable
        Returns a fresh plan source (:class:`robots.control.PlanSource`) sampling at ``control.rate_hz``.
    duration_s : float
        Simulated time of each run [s].
    pushes : tuple of Push
        The pushes of the pushed and the time-indexed runs.
    control : ControlSettings
        Rate, gains and integration of every run.
    q0 : array-like, shape (nq,), optional
        Initial configuration [rad] (default the zero posture).
    with_indexed : bool
        Whether to run the time-indexed comparison.
    progress : callable(t_s, duration_s), optional
        Progress of each run (:func:`robots.control.simulate`).

    Returns
    -------
    PushExperiment
        The runs and the pushes.
    """
    free = simulate(robot, joint_map, make_planner(), duration_s=duration_s, control=control, q0=q0,
                    progress=progress)
    pushed = simulate(robot, joint_map, make_planner(), duration_s=duration_s, control=control, q0=q0,
                      pushes=pushes, progress=progress)
    indexed = None
    if with_indexed:
        ref = TimeIndexedPlanner(free.q_desired, free.qd_desired, None, rate_hz=control.rate_hz)
        indexed = simulate(robot, joint_map, ref, duration_s=duration_s, control=control, q0=q0, pushes=pushes,
                           progress=progress)
    return PushExperiment(free=free, pushed=pushed, indexed=indexed, pushes=tuple(pushes))


def run_model_experiment(model, *, robot: Robot, joint_map: JointMap, pushes: tuple[Push, ...],
                         control: ControlSettings = DEFAULT_CONTROL, policy: str = "timed", settle_s: float = 1.5,
                         with_indexed: bool = True, progress=None) -> PushExperiment:
    """The push experiment for a fitted movement model.

    The robot starts at rest in the model's start posture and runs until ``settle_s`` after the later of the
    movement's end and the last release; the TFS plan is fed the realised angles (:class:`TFSPlanner`).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The fitted model; every DOF must be in ``joint_map``.
    robot : Robot
        The robot, fixed at its root.
    joint_map : JointMap
        Maps (at least) the model's DOFs.
    pushes : tuple of Push
        The pushes.
    control : ControlSettings
        Rate, gains and integration (the plan is sampled at ``control.rate_hz``).
    policy : str
        Sub-goal policy of the plan, ``'timed'`` or ``'triggered'``.
    settle_s : float
        Simulated time after the movement and the last push [s].
    with_indexed : bool
        Whether to run the time-indexed comparison.
    progress : callable(t_s, duration_s), optional
        Progress of each run.

    Returns
    -------
    PushExperiment
        The runs and the pushes.

    Raises
    ------
    ValueError
        When the joint map lacks a DOF of the model.
    """
    missing = [d for d in model.joint_names if d not in joint_map.dofs]
    if missing:
        raise ValueError(f"the joint map of {robot.name!r} has no joint for {missing}; it maps {list(joint_map.dofs)}")
    jm = joint_map.select(model.joint_names)
    end = max([model.duration_s] + [p.t_end_s for p in pushes])
    q0 = jm.to_q(np.asarray(model.start, dtype=float), robot.neutral())
    return run_push_experiment(robot, jm, lambda: TFSPlanner(model, rate_hz=control.rate_hz, policy=policy),
                               duration_s=end + settle_s, pushes=pushes, control=control, q0=q0,
                               with_indexed=with_indexed, progress=progress)
