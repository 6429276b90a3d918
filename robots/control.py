"""Computed-torque control of a fixed-base robot at a fixed control rate (paper §3.2, DESIGN §5).

Every control period dt = 1 / rate_hz (420 Hz in the paper) the planner sees the realised angles theta_R of the
driven DOFs and returns the desired angles, velocities and accelerations; the controller computes

    a_ref = theta_dd + Kd (theta_d - qd) + Kp (theta - q)        (driven joints, in URDF coordinates)
    a_ref = Kd (0 - qd) + Kp (q0 - q)                            (every other joint holds its initial posture)
    tau   = rnea(q, qd, a_ref)                                   (Pinocchio's recursive Newton-Euler)

clips tau at the torque limits (URDF efforts by default; peaks and time saturated are reported) and holds it over
the period (zero-order hold). The plant is the same rigid-body model, integrated with forward dynamics
(``pinocchio.aba``, with external pushes as ``fext``) in ``substeps`` steps per period.

Integrator (``integrator=``): ``"semi_implicit_euler"`` (default; v += h qdd(q, v); q += h v, symplectic,
first order) or ``"rk4"`` (classical Runge-Kutta with the torque held, fourth order, 4 aba calls per step).
Measured on human.urdf (tests/test_robots.py::test_integrator_convergence_order, and the numbers below):

* convergence order with the torque held (passive arm swing, 0.25 s, against RK4 at h = 0.25/2048 s): observed
  order 1.0 for semi-implicit Euler, 4.0 for RK4;
* in the closed loop (Kp = 400, Kd = 40, the 4 right-arm DOFs of human.urdf along a 1 s minimum-jerk reach),
  against RK4 with 16 substeps: semi-implicit Euler with 1 substep differs by at most 1.0e-3 rad without a push
  (tracking error 6e-4 rad, RMS < 0.1 deg either way); with the paper's 80 N wrist push (deflection 1.0 rad) it
  differs by 0.026 rad (2.6 % of the effect), with 8 substeps by 3.4e-3 rad, RK4 with 1 substep by 3.5e-3 rad
  (tests/test_robots.py::test_rk4_closed_loop_agrees_with_default).
* the passive 36-DOF body (tau = 0) is not a usable energy-drift benchmark: its light hands and feet swing
  chaotically and every fixed-step scheme at 1/420 s blows up within 2 s; the controlled loop above is the
  relevant measure.

Semi-implicit Euler with one substep is the default because it needs no aba call when nothing perturbs the arm
(below) and its error is small against what is measured; pass ``substeps=8`` (or ``integrator="rk4"``) for
quantitative push responses.

Speed: without a push and without saturation, aba(q, qd, rnea(q, qd, a_ref)) = a_ref exactly (forward dynamics
undoes inverse dynamics at the same state), so the first substep of a period uses qdd = a_ref and skips the aba
call (``skip_redundant_aba=True``; the test suite checks the two paths agree to 1e-9). During a push or when a
torque saturates, aba is called. One rnea per period plus ~10 small numpy operations: see
``SimulationResult.real_time_factor``.

Joint position limits are not simulated (the model has no joint-limit contact); torque limits are.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Callable, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from robots.joint_map import JointMap
from robots.models import Robot, RobotError

__all__ = [
    "INTEGRATORS",
    "HoldPlanner",
    "Planner",
    "Push",
    "SaturationReport",
    "SimulationResult",
    "TimeIndexedPlanner",
    "TorqueSaturationWarning",
    "external_forces",
    "integrate_held_torque",
    "simulate",
]

INTEGRATORS = ("semi_implicit_euler", "rk4")


class TorqueSaturationWarning(UserWarning):
    """Commanded torques exceeded the limits and were clipped (details in ``SimulationResult.saturation``)."""


def _vec3(name, value) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise RobotError(f"{name} must be a finite 3-vector, got {value!r}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True)
class Push:
    """An external force on a frame over a time window (e.g. the paper's 80 N on the wrist, Figure 6).

    Attributes
    ----------
    frame : str — frame name (link or joint) of the robot; the force acts at the frame's origin.
    force_n : array-like, shape (3,) — force in the world frame [N] (80 N downward on human.urdf: (0, -80, 0)).
    t_start_s, t_end_s : float — active for t_start_s <= t < t_end_s [s].
    """

    frame: str
    force_n: np.ndarray
    t_start_s: float
    t_end_s: float

    def __post_init__(self):
        object.__setattr__(self, "force_n", _vec3("Push.force_n", self.force_n))
        if not isinstance(self.frame, str) or not self.frame:
            raise RobotError(f"Push.frame must be a frame name, got {self.frame!r}")
        if not (math.isfinite(self.t_start_s) and math.isfinite(self.t_end_s) and self.t_end_s > self.t_start_s):
            raise RobotError(f"Push needs finite t_start_s < t_end_s, got {self.t_start_s!r}, {self.t_end_s!r}")

    def active(self, t_s: float) -> bool:
        """Whether the force acts at time ``t_s`` [s]."""
        return self.t_start_s <= t_s < self.t_end_s


@runtime_checkable
class Planner(Protocol):
    """What the controller asks for once per control period (the TFS plugs in here).

    ``reset(theta_R0)`` is called once with the initial realised angles, shape (n,) [rad]. ``step(theta_R)`` is
    called at the start of every period with the realised angles of the driven DOFs in canonical coordinates,
    shape (n,) [rad] (a fresh array), and returns ``(theta, theta_d, theta_dd)``, each shape (n,)
    ([rad], [rad/s], [rad/s^2]): the reference held over that period. The returned arrays are copied into the
    logs before the next call, so a planner may return views of its own buffers.
    """

    def reset(self, theta_R0: np.ndarray) -> None: ...

    def step(self, theta_R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class TimeIndexedPlanner:
    """Replays sampled references, one row per control period (ignores theta_R; holds the last row at the end).

    Parameters
    ----------
    theta : array-like, shape (n_steps, n) — desired angles at t_k = k / rate_hz [rad].
    theta_d, theta_dd : array-like, shape (n_steps, n), optional — velocities [rad/s] and accelerations
        [rad/s^2]; default: central differences of ``theta`` (``numpy.gradient``) at ``rate_hz``.
    rate_hz : float — sample rate of the rows; must equal the controller's rate (checked by :func:`simulate`).
    """

    def __init__(self, theta, theta_d=None, theta_dd=None, *, rate_hz: float = 420.0):
        theta = np.array(theta, dtype=float)
        if theta.ndim != 2 or theta.shape[0] < 2 or not np.all(np.isfinite(theta)):
            raise RobotError(f"theta must be finite with shape (n_steps >= 2, n), got {theta.shape}")
        dt = 1.0 / float(rate_hz)
        theta_d = np.gradient(theta, dt, axis=0) if theta_d is None else np.array(theta_d, dtype=float)
        theta_dd = np.gradient(theta_d, dt, axis=0) if theta_dd is None else np.array(theta_dd, dtype=float)
        for name, a in (("theta_d", theta_d), ("theta_dd", theta_dd)):
            if a.shape != theta.shape or not np.all(np.isfinite(a)):
                raise RobotError(f"{name} must be finite with the shape of theta {theta.shape}, got {a.shape}")
        self.rate_hz = float(rate_hz)
        self._rows = [(theta[k], theta_d[k], theta_dd[k]) for k in range(theta.shape[0])]
        self._hold = (theta[-1], np.zeros(theta.shape[1]), np.zeros(theta.shape[1]))
        self._k = 0

    @property
    def n_dofs(self) -> int:
        """Number of DOFs n."""
        return self._hold[0].shape[0]

    def reset(self, theta_R0: np.ndarray) -> None:
        """Rewind to the first row (``theta_R0`` is ignored)."""
        self._k = 0

    def step(self, theta_R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next row ``(theta, theta_d, theta_dd)``; after the last row: hold its angle at rest."""
        k = self._k
        self._k = k + 1
        rows = self._rows
        return rows[k] if k < len(rows) else self._hold


class HoldPlanner:
    """Holds the initial angles (or ``theta``) at rest: the trivial planner (posture control, timing)."""

    def __init__(self, theta=None):
        self._theta = None if theta is None else np.array(theta, dtype=float)
        self._out = None

    def reset(self, theta_R0: np.ndarray) -> None:
        """Latch ``theta`` (default: ``theta_R0``), zero velocity and acceleration."""
        th = np.array(theta_R0, dtype=float) if self._theta is None else self._theta
        self._out = (th, np.zeros_like(th), np.zeros_like(th))

    def step(self, theta_R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The latched reference."""
        return self._out


@dataclass(frozen=True, kw_only=True, eq=False)
class SaturationReport:
    """Torque monitoring over a run (the paper: "joint torques monitored and limited").

    Attributes
    ----------
    joint_names : tuple of str, length nv
    limit_nm : ndarray, shape (nv,) — torque limits used [N m].
    peak_abs_tau_nm : ndarray, shape (nv,) — peak |commanded torque| before clipping [N m].
    saturated_time_s : ndarray, shape (nv,) — time during which the command exceeded the limit [s].
    """

    joint_names: tuple[str, ...]
    limit_nm: np.ndarray
    peak_abs_tau_nm: np.ndarray
    saturated_time_s: np.ndarray

    @property
    def any_saturated(self) -> bool:
        """Whether any joint saturated."""
        return bool(np.any(self.saturated_time_s > 0))

    @property
    def saturated_joints(self) -> tuple[str, ...]:
        """Names of the joints that saturated, worst first."""
        order = np.argsort(-self.saturated_time_s, kind="stable")
        return tuple(self.joint_names[i] for i in order if self.saturated_time_s[i] > 0)

    def summary(self) -> str:
        """One line per saturated joint (or 'no saturation')."""
        if not self.any_saturated:
            return "no saturation"
        lines = []
        for name in self.saturated_joints:
            i = self.joint_names.index(name)
            lines.append(f"{name}: peak |tau| {self.peak_abs_tau_nm[i]:.3g} N m > limit {self.limit_nm[i]:.3g} "
                         f"N m for {self.saturated_time_s[i]:.3g} s")
        return "; ".join(lines)


@dataclass(frozen=True, kw_only=True, eq=False)
class SimulationResult:
    """A closed-loop run. K = number of control periods; rows are sampled at the start of each period.

    Attributes
    ----------
    dofs : tuple of str, length n — driven canonical DOFs (column order below).
    time_s : ndarray, shape (K,) — t_k = k / rate_hz [s].
    q_desired, qd_desired : ndarray, shape (K, n) — planner output theta, theta_d (canonical) [rad], [rad/s].
    q_real, qd_real : ndarray, shape (K, n) — realised theta_R and its rate (canonical) [rad], [rad/s].
    tau : ndarray, shape (K, n) — applied (clipped) torque of the driven URDF joints, URDF sign [N m].
    q, qd : ndarray, shape (K, nq) — full configuration and velocity [rad], [rad/s].
    tau_full : ndarray, shape (K, nv) — applied torque of every joint [N m].
    q_final, qd_final : ndarray, shape (nq,) — state at t = K / rate_hz.
    saturation : SaturationReport
    rate_hz, substeps, integrator, kp, kd, pushes — the settings used (kp, kd: shape (nv,)).
    wall_time_s : float — wall-clock time of the loop [s]; real_time_factor = duration / wall time.
    """

    dofs: tuple[str, ...]
    time_s: np.ndarray
    q_desired: np.ndarray
    qd_desired: np.ndarray
    q_real: np.ndarray
    qd_real: np.ndarray
    tau: np.ndarray
    q: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    tau_full: np.ndarray = field(repr=False)
    q_final: np.ndarray = field(repr=False)
    qd_final: np.ndarray = field(repr=False)
    saturation: SaturationReport
    rate_hz: float
    substeps: int
    integrator: str
    kp: np.ndarray = field(repr=False)
    kd: np.ndarray = field(repr=False)
    pushes: tuple[Push, ...]
    wall_time_s: float

    @property
    def duration_s(self) -> float:
        """Simulated time [s]."""
        return len(self.time_s) / self.rate_hz

    @property
    def real_time_factor(self) -> float:
        """Simulated time / wall-clock time."""
        return self.duration_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    @property
    def tracking_error(self) -> np.ndarray:
        """q_real - q_desired, shape (K, n) [rad]."""
        return self.q_real - self.q_desired


def _gain(name, value, nv, *, allow_inf=False) -> np.ndarray:
    a = np.array(np.broadcast_to(np.asarray(value, dtype=float), (nv,))) if np.ndim(value) == 0 else \
        np.array(value, dtype=float)
    finite = np.all(~np.isnan(a)) if allow_inf else np.all(np.isfinite(a))
    if a.shape != (nv,) or not finite or np.any(a < 0):
        raise RobotError(f"{name} must be a non-negative scalar or shape ({nv},), got {value!r}")
    return a


class _PushForces:
    """Evaluates pushes as Pinocchio ``fext`` (local joint frames) for a given q and t (internal).

    A world force F at the origin of a frame attached to joint i, at r (joint-frame coordinates, the frame's
    placement), is the local spatial force f = R_i^T F, n = r x f, i.e. (f; n) = [I; [r]x] R_i^T F.
    """

    def __init__(self, robot: Robot, pushes: tuple[Push, ...]):
        self.model = robot.model
        self.data = robot.model.createData()
        self.fext = pin.StdVec_Force()
        for _ in range(robot.model.njoints):
            self.fext.append(pin.Force.Zero())
        self.items = []
        for p in pushes:
            fid = robot.frame_id(p.frame)
            frame = robot.model.frames[fid]
            r = frame.placement.translation
            lever = np.vstack([np.eye(3), np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])])
            self.items.append((p, int(frame.parentJoint), lever, p.force_n))
        self.joints = sorted({j for _, j, _, _ in self.items})
        self._zero6 = np.zeros(6)

    def __call__(self, q: np.ndarray, t_s: float):
        """``fext`` at (q, t), or None when no push is active."""
        active = [item for item in self.items if item[0].t_start_s <= t_s < item[0].t_end_s]
        if not active:
            return None
        pin.forwardKinematics(self.model, self.data, q)
        fext, oMi = self.fext, self.data.oMi
        if len(active) == 1:
            _, j, lever, force = active[0]
            fext[j].vector = lever @ (oMi[j].rotation.T @ force)
            return fext
        acc = {j: self._zero6.copy() for j in self.joints}
        for _, j, lever, force in active:
            acc[j] += lever @ (oMi[j].rotation.T @ force)
        for j, vec in acc.items():
            fext[j].vector = vec
        return fext


def external_forces(robot: Robot, q, pushes, t_s: float = 0.0):
    """The pushes active at ``t_s`` as Pinocchio ``fext`` (one spatial force per joint, local joint frame).

    A world force F at the origin p of a frame attached to joint i becomes, in joint i's frame,
    f = R_i^T F and n = r x f with r the frame's position in the joint frame (``frame.placement``).

    Parameters
    ----------
    robot : Robot
    q : array-like, shape (nq,) [rad]
    pushes : iterable of Push
    t_s : float [s]

    Returns
    -------
    pinocchio.StdVec_Force of length njoints (all zero when no push is active).
    """
    pf = _PushForces(robot, tuple(pushes))
    out = pf(np.asarray(q, dtype=float), t_s)
    return pf.fext if out is None else out


def _rk4_step(model, data, q, v, tau, h, fext_fn, t_s, a0=None):
    def acc(qq, vv, tt):
        fext = fext_fn(qq, tt) if fext_fn is not None else None
        return pin.aba(model, data, qq, vv, tau) if fext is None else pin.aba(model, data, qq, vv, tau, fext)

    k1v = acc(q, v, t_s) if a0 is None else a0
    k1q = v
    k2q = v + 0.5 * h * k1v
    k2v = acc(q + 0.5 * h * k1q, k2q, t_s + 0.5 * h)
    k3q = v + 0.5 * h * k2v
    k3v = acc(q + 0.5 * h * k2q, k3q, t_s + 0.5 * h)
    k4q = v + h * k3v
    k4v = acc(q + h * k3q, k4q, t_s + h)
    q_new = q + (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
    v_new = v + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
    return q_new, v_new


def integrate_held_torque(robot: Robot, q, qd, tau, *, duration_s: float, steps: int,
                          integrator: str = "semi_implicit_euler", pushes=(), t0_s: float = 0.0):
    """Integrate the plant with a constant torque (the zero-order hold of one control period, or longer).

    Parameters
    ----------
    robot : Robot
    q, qd : array-like, shape (nq,), (nv,) — initial state [rad], [rad/s].
    tau : array-like, shape (nv,) — held joint torque [N m].
    duration_s : float — integration time [s].
    steps : int — number of equal steps.
    integrator : str — one of INTEGRATORS.
    pushes : iterable of Push — external forces (evaluated at each stage's time and configuration).
    t0_s : float — start time, for the push windows [s].

    Returns
    -------
    (q, qd) : ndarray, shapes (nq,), (nv,) — the final state (new arrays).
    """
    if integrator not in INTEGRATORS:
        raise RobotError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    if int(steps) < 1 or not duration_s > 0:
        raise RobotError(f"need steps >= 1 and duration_s > 0, got {steps!r}, {duration_s!r}")
    model, data = robot.model, robot.model.createData()
    q = np.array(q, dtype=float)
    v = np.array(qd, dtype=float)
    tau = np.array(tau, dtype=float)
    pf = _PushForces(robot, tuple(pushes)) if pushes else None
    h = float(duration_s) / int(steps)
    for s in range(int(steps)):
        t = t0_s + s * h
        if integrator == "rk4":
            q, v = _rk4_step(model, data, q, v, tau, h, pf, t)
        else:
            fext = pf(q, t) if pf is not None else None
            a = pin.aba(model, data, q, v, tau) if fext is None else pin.aba(model, data, q, v, tau, fext)
            v = v + h * a
            q = q + h * v
    return q, v


class PlantDivergedError(RobotError):
    """The simulated robot left any usable state (pushed too hard, or controlled too coarsely)."""


_OFF_PLAN_RAD = 0.5
"""A planner that fails while a driven joint is this far (29 deg) or further from the plan fails because of the
robot: the plant was driven off course (a push too strong, control too coarse), not because of the model."""


def _diverged(t_s: float, off_plan_rad: float) -> str:
    how = ("its state is no longer finite" if not math.isfinite(off_plan_rad)
           else f"a joint is {math.degrees(off_plan_rad):.3g} deg off the plan")
    return (f"the robot diverged at t = {t_s:.3f} s ({how}, further than the TFS can follow): the pushes are too "
            "strong, or the control rate or the plant substeps too low for these gains; lower the push force, or "
            "raise the rate or the substeps")


def simulate(robot: Robot, joint_map: JointMap, planner: Planner, *, duration_s: float, rate_hz: float = 420.0,
             kp=400.0, kd=40.0, pushes=(), torque_limits=None, substeps: int = 1,
             integrator: str = "semi_implicit_euler", q0=None, qd0=None,
             progress: Callable[[float, float], None] | None = None,
             skip_redundant_aba: bool = True) -> SimulationResult:
    """Closed-loop computed-torque control of ``robot`` following ``planner`` (see the module docstring).

    Parameters
    ----------
    robot : Robot
    joint_map : JointMap — the driven DOFs (canonical names) and their URDF joints; validated for ``robot``.
    planner : Planner — called once per control period with theta_R, shape (n,), returns the reference.
    duration_s : float — simulated time [s]; K = round(duration_s * rate_hz) periods.
    rate_hz : float — control rate (paper: 420 Hz); the torque is held over each period.
    kp, kd : float or array-like shape (nv,) — PD gains [1/s^2], [1/s] on every joint (undriven joints hold q0).
    pushes : iterable of Push — external forces (world frame) on named frames over time windows.
    torque_limits : None, float or array-like shape (nv,) — |tau| limits [N m]; None: the URDF efforts.
    substeps : int — plant integration steps per control period (>= 1).
    integrator : str — ``'semi_implicit_euler'`` (default) or ``'rk4'``.
    q0, qd0 : array-like, shape (nq,), (nv,), optional — initial state (default: zero posture, at rest).
    progress : callable(t_s, duration_s), optional — called about once per simulated second and at the end.
    skip_redundant_aba : bool — use qdd = a_ref in the first substep when no push acts and no torque saturates
        (exact: aba(rnea(a)) = a); False always calls aba (for checking).

    Returns
    -------
    SimulationResult

    Raises
    ------
    RobotError — a map for another robot, bad gains/limits/settings, a planner output of the wrong shape, an
        unknown push frame, or a run that diverged (non-finite state).

    Warns
    -----
    TorqueSaturationWarning — when any commanded torque exceeded its limit.
    """
    model = robot.model
    nq, nv, n = robot.nq, robot.nv, len(joint_map)
    if joint_map.robot_name != robot.name or joint_map.nq != nq:
        raise RobotError(f"joint map is for robot {joint_map.robot_name!r} (nq = {joint_map.nq}), "
                         f"not {robot.name!r} (nq = {nq}); load it with load_joint_map(robot)")
    if integrator not in INTEGRATORS:
        raise RobotError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise RobotError(f"rate_hz must be positive, got {rate_hz!r}")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise RobotError(f"duration_s must be positive, got {duration_s!r}")
    if int(substeps) != substeps or substeps < 1:
        raise RobotError(f"substeps must be an integer >= 1, got {substeps!r}")
    planner_rate = getattr(planner, "rate_hz", None)
    if planner_rate is not None and abs(planner_rate - rate_hz) > 1e-9 * rate_hz:
        raise RobotError(f"planner samples at {planner_rate} Hz but the controller runs at {rate_hz} Hz")
    kp_v, kd_v = _gain("kp", kp, nv), _gain("kd", kd, nv)
    if torque_limits is None:
        lim = np.array(robot.effort_limits, dtype=float)
    else:
        lim = _gain("torque_limits", torque_limits, nv, allow_inf=True)
    neg_lim = -lim
    pushes = tuple(pushes)
    for p in pushes:
        if not isinstance(p, Push):
            raise RobotError(f"pushes must be Push values, got {type(p).__name__}")
    pf = _PushForces(robot, pushes) if pushes else None
    q = robot.neutral() if q0 is None else np.array(q0, dtype=float)
    v = np.zeros(nv) if qd0 is None else np.array(qd0, dtype=float)
    if q.shape != (nq,) or v.shape != (nv,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise RobotError(f"q0, qd0 must be finite with shapes ({nq},), ({nv},), got {q.shape}, {v.shape}")

    dt = 1.0 / float(rate_hz)
    h = dt / int(substeps)
    K = int(round(duration_s * rate_hz))
    if K < 1:
        raise RobotError(f"duration_s = {duration_s} is shorter than one control period ({dt} s)")
    data = model.createData()
    idx, sign, off = joint_map.index, joint_map.sign, joint_map.offset_rad
    ident = joint_map.is_identity
    # Driven joints as a slice when they are contiguous in v (cheaper than fancy indexing).
    contiguous = n > 0 and np.array_equal(idx, np.arange(idx[0], idx[0] + n))
    sel = slice(int(idx[0]), int(idx[0]) + n) if contiguous else idx
    sel_v = slice(nv + int(idx[0]), nv + int(idx[0]) + n) if contiguous else idx + nv
    # State x = [q; v] and reference x_ref = [q_ref; v_ref] in one buffer each: one store, one subtract.
    x = np.concatenate([q, v])
    q, v = x[:nq], x[nq:]
    x_ref = np.concatenate([q, np.zeros(nv)])
    gains = np.concatenate([kp_v, kd_v])
    err = np.empty(nq + nv)
    err_q, err_v = err[:nq], err[nq:]
    a_ff = np.zeros(nv)
    a_ref = np.empty(nv)
    tau_app = np.empty(nv)
    tmp = np.empty(nv)
    X = np.empty((K, nq + nv))
    TAU = np.empty((K, nv))
    TH = np.empty((K, n))
    THD = np.empty((K, n))
    # Ticks in which some push can act (per-substep times are checked inside).
    push_tick = [False] * K
    for p in pushes:
        k0 = max(0, int(math.floor(p.t_start_s * rate_hz)))
        k1 = min(K, int(math.ceil(p.t_end_s * rate_hz)) + 1)
        for k in range(k0, k1):
            push_tick[k] = True
    use_rk4 = integrator == "rk4"
    nsub = int(substeps)
    simple = not use_rk4 and nsub == 1 and skip_redundant_aba
    progress_every = max(1, int(round(rate_hz)))
    rnea, aba, subtract, multiply, minimum, maximum, add = (pin.rnea, pin.aba, np.subtract, np.multiply,
                                                           np.minimum, np.maximum, np.add)

    planner.reset(q[idx] if ident else sign * (q[idx] - off))
    t_wall = time.perf_counter()
    for k in range(K):
        X[k] = x
        theta_R = q[idx] if ident else sign * (q[idx] - off)
        try:
            th, thd, thdd = planner.step(theta_R)
        except (ValueError, RuntimeError) as exc:
            off_plan = np.abs(theta_R - TH[k - 1]) if k else np.zeros(n)
            if not (np.all(np.isfinite(off_plan)) and np.all(off_plan < _OFF_PLAN_RAD)):
                raise PlantDivergedError(_diverged(k * dt, float(np.max(np.nan_to_num(off_plan, nan=np.inf))))) from exc
            raise
        if k == 0:
            for name, arr in (("theta", th), ("theta_d", thd), ("theta_dd", thdd)):
                if np.shape(arr) != (n,):
                    raise RobotError(f"planner.step returned {name} of shape {np.shape(arr)}, expected ({n},)")
        TH[k] = th
        THD[k] = thd
        if ident:
            x_ref[sel] = th
            x_ref[sel_v] = thd
            a_ff[sel] = thdd
        else:
            x_ref[sel] = off + sign * th
            x_ref[sel_v] = sign * thd
            a_ff[sel] = sign * thdd
        # a_ref = a_ff + Kp (q_ref - q) + Kd (v_ref - v)
        subtract(x_ref, x, out=err)
        multiply(err, gains, out=err)
        add(err_q, err_v, out=a_ref)
        a_ref += a_ff
        tau = rnea(model, data, q, v, a_ref)
        TAU[k] = tau
        minimum(tau, lim, out=tau_app)
        maximum(tau_app, neg_lim, out=tau_app)
        exact = skip_redundant_aba and tau_app.tobytes() == tau.tobytes()
        if simple and exact and not push_tick[k]:
            # qdd = aba(q, v, rnea(q, v, a_ref)) = a_ref: semi-implicit Euler without the aba call.
            multiply(a_ref, h, out=tmp)
            v += tmp
            multiply(v, h, out=tmp)
            q += tmp
        else:
            t = k * dt
            for s in range(nsub):
                ts = t + s * h
                if use_rk4:
                    a0 = a_ref if (s == 0 and exact and (pf is None or pf(q, ts) is None)) else None
                    q_new, v_new = _rk4_step(model, data, q, v, tau_app, h, pf, ts, a0)
                    q[:] = q_new
                    v[:] = v_new
                    continue
                fext = pf(q, ts) if pf is not None and push_tick[k] else None
                if s == 0 and exact and fext is None:
                    acc = a_ref
                elif fext is None:
                    acc = aba(model, data, q, v, tau_app)
                else:
                    acc = aba(model, data, q, v, tau_app, fext)
                multiply(acc, h, out=tmp)
                v += tmp
                multiply(v, h, out=tmp)
                q += tmp
        if progress is not None and (k + 1) % progress_every == 0:
            progress((k + 1) * dt, K * dt)
    wall = time.perf_counter() - t_wall
    if progress is not None and K % progress_every:
        progress(K * dt, K * dt)

    if not np.all(np.isfinite(X)):
        raise PlantDivergedError(_diverged(float(np.argmax(~np.all(np.isfinite(X), axis=1))) * dt, math.inf))
    Q, V = X[:, :nq], X[:, nq:]
    bad = ~(np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(TAU), axis=1) & np.all(np.isfinite(TH), axis=1))
    if bad.any() or not np.all(np.isfinite(q)):
        k_bad = int(np.argmax(bad)) if bad.any() else K
        raise RobotError(f"simulation diverged: non-finite state, torque or planner output at t = {k_bad * dt:.4f} s "
                         f"(period {k_bad}); lower the gains, raise substeps or check the planner")
    abs_tau = np.abs(TAU)
    sat = abs_tau > lim
    report = SaturationReport(joint_names=robot.joint_names, limit_nm=_ro(lim),
                              peak_abs_tau_nm=_ro(abs_tau.max(axis=0)), saturated_time_s=_ro(sat.sum(axis=0) * dt))
    if report.any_saturated:
        warnings.warn(f"torque saturation: {report.summary()}", TorqueSaturationWarning, stacklevel=2)
    tau_full = np.clip(TAU, neg_lim, lim)
    return SimulationResult(
        dofs=joint_map.dofs, time_s=_ro(np.arange(K) * dt), q_desired=_ro(TH), qd_desired=_ro(THD),
        q_real=_ro(joint_map.from_q(Q)), qd_real=_ro(joint_map.rate_from_v(V)), tau=_ro(tau_full[:, idx]),
        q=_ro(Q), qd=_ro(V), tau_full=_ro(tau_full), q_final=_ro(q.copy()), qd_final=_ro(v.copy()), saturation=report,
        rate_hz=float(rate_hz), substeps=nsub, integrator=integrator, kp=_ro(kp_v), kd=_ro(kd_v), pushes=pushes,
        wall_time_s=wall)


def _ro(a) -> np.ndarray:
    a = np.asarray(a)
    a.setflags(write=False)
    return a
