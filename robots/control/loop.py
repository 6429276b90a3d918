"""The closed loop: computed-torque control of a fixed-base robot at a fixed control rate.

:func:`simulate` is three steps: the inputs are checked and turned into one :class:`_Setup` (:func:`_setup`),
every control period is one call of :meth:`_Loop.period` (the plan source, the control law, the plant over the
period), and the logs become one :class:`~robots.control.results.SimulationResult` (:func:`_result`).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin

from robots.joint_map import JointMap
from robots.models import Robot, RobotError
from tfs.params import CONTROL_RATE_HZ, SERVO_GAINS

from .plans import PlanSource
from .plant import INTEGRATORS, Plant, Push
from .results import PlantDivergedError, SaturationReport, SimulationResult, TorqueSaturationWarning, read_only

__all__ = ["ControlSettings", "DEFAULT_CONTROL", "simulate"]


@dataclass(frozen=True, kw_only=True, eq=False)
class ControlSettings:
    """How the controller and the plant run: rate, gains, torque limits and integration.

    Parameters
    ----------
    rate_hz : float
        Control rate [Hz] (default :data:`tfs.params.CONTROL_RATE_HZ`, the paper's 420 Hz); the torque is held
        over each period of 1 / ``rate_hz``.
    kp, kd : float or array-like, shape (nv,)
        PD gains [1/s^2], [1/s] on every joint; undriven joints hold their initial posture (default
        :data:`tfs.params.SERVO_GAINS`).
    torque_limits : None, float or array-like, shape (nv,)
        Limits of |tau| [N m]; None: the URDF efforts.
    substeps : int
        Plant integration steps per control period (>= 1).
    integrator : str
        ``'semi_implicit_euler'`` or ``'rk4'`` (:data:`robots.control.INTEGRATORS`).
    skip_redundant_aba : bool
        Use :math:`\\ddot q = a_{ref}` in the first substep when no push acts and no torque saturates (exact:
        ``aba(rnea(a)) = a``); False always calls aba (for checking).

    Raises
    ------
    RobotError
        For an unknown integrator, a rate that is not positive and finite, or ``substeps`` not an integer >= 1.
    """

    rate_hz: float = CONTROL_RATE_HZ
    kp: float | np.ndarray = SERVO_GAINS.kp_per_s2
    kd: float | np.ndarray = SERVO_GAINS.kd_per_s
    torque_limits: float | np.ndarray | None = None
    substeps: int = 1
    integrator: str = "semi_implicit_euler"
    skip_redundant_aba: bool = True

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise RobotError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise RobotError(f"rate_hz must be positive, got {self.rate_hz!r}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise RobotError(f"substeps must be an integer >= 1, got {self.substeps!r}")


DEFAULT_CONTROL = ControlSettings()
"""The demo's controller: 420 Hz, :data:`tfs.params.SERVO_GAINS`, URDF effort limits, one semi-implicit Euler
substep."""


def _gain(name, value, nv, *, allow_inf=False) -> np.ndarray:
    a = np.array(np.broadcast_to(np.asarray(value, dtype=float), (nv,))) if np.ndim(value) == 0 else \
        np.array(value, dtype=float)
    finite = np.all(~np.isnan(a)) if allow_inf else np.all(np.isfinite(a))
    if a.shape != (nv,) or not finite or np.any(a < 0):
        raise RobotError(f"{name} must be a non-negative scalar or shape ({nv},), got {value!r}")
    return a


_OFF_PLAN_RAD = 0.5
"""A plan source that fails while a driven joint is this far (29 deg) or further from the plan fails because of
the robot: the plant was driven off course (a push too strong, control too coarse), not because of the model."""


def _diverged(t_s: float, off_plan_rad: float) -> str:
    how = ("its state is no longer finite" if not math.isfinite(off_plan_rad)
           else "its joints spin without bound" if off_plan_rad > 2 * math.pi
           else f"a joint is {math.degrees(off_plan_rad):.3g} deg off the plan")
    return (f"the robot diverged at t = {t_s:.3f} s ({how}, further than the TFS can follow): the pushes are too "
            "strong, or the control rate or the plant substeps too low for these gains; lower the push force, or "
            "raise the rate or the substeps")


@dataclass(frozen=True, kw_only=True, eq=False)
class _Setup:
    """The checked inputs of one run: gains and limits per joint, initial state, periods, the plant."""

    kp: np.ndarray
    kd: np.ndarray
    limits: np.ndarray
    pushes: tuple[Push, ...]
    q0: np.ndarray
    qd0: np.ndarray
    dt: float
    n_periods: int
    data: object
    plant: Plant


def _setup(robot: Robot, joint_map: JointMap, planner: PlanSource, duration_s: float, control: ControlSettings,
           pushes, q0, qd0) -> _Setup:
    """Check the inputs of :func:`simulate` (raising :class:`RobotError`) and prepare the run."""
    nq, nv = robot.nq, robot.nv
    rate_hz = control.rate_hz
    if joint_map.robot_name != robot.name or joint_map.nq != nq:
        raise RobotError(f"joint map is for robot {joint_map.robot_name!r} (nq = {joint_map.nq}), "
                         f"not {robot.name!r} (nq = {nq}); load it with load_joint_map(robot)")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise RobotError(f"duration_s must be positive, got {duration_s!r}")
    planner_rate = getattr(planner, "rate_hz", None)
    if planner_rate is not None and abs(planner_rate - rate_hz) > 1e-9 * rate_hz:
        raise RobotError(f"planner samples at {planner_rate} Hz but the controller runs at {rate_hz} Hz")
    kp_v, kd_v = _gain("kp", control.kp, nv), _gain("kd", control.kd, nv)
    if control.torque_limits is None:
        lim = np.array(robot.effort_limits, dtype=float)
    else:
        lim = _gain("torque_limits", control.torque_limits, nv, allow_inf=True)
    pushes = tuple(pushes)
    for p in pushes:
        if not isinstance(p, Push):
            raise RobotError(f"pushes must be Push values, got {type(p).__name__}")
    dt = 1.0 / float(rate_hz)
    data = robot.model.createData()
    plant = Plant(robot, pushes, integrator=control.integrator, substeps=int(control.substeps),
                  h=dt / int(control.substeps), data=data)
    q = robot.neutral() if q0 is None else np.array(q0, dtype=float)
    v = np.zeros(nv) if qd0 is None else np.array(qd0, dtype=float)
    if q.shape != (nq,) or v.shape != (nv,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise RobotError(f"q0, qd0 must be finite with shapes ({nq},), ({nv},), got {q.shape}, {v.shape}")
    K = int(round(duration_s * rate_hz))
    if K < 1:
        raise RobotError(f"duration_s = {duration_s} is shorter than one control period ({dt} s)")
    return _Setup(kp=kp_v, kd=kd_v, limits=lim, pushes=pushes, q0=q, qd0=v, dt=dt, n_periods=K, data=data,
                  plant=plant)


class _Loop:
    """The state, the reference and the logs of a run; ``period(k, planner)`` runs control period ``k``.

    Every period: the plan source sees :math:`\\theta_R`, the control law

    .. math:: a_{ref} = \\ddot\\theta_d + K_d (\\dot\\theta_d - \\dot q) + K_p (\\theta_d - q), \\qquad
              \\tau = \\mathrm{rnea}(q, \\dot q, a_{ref})

    gives the torque (clipped at the limits), and the plant integrates over the period with it held.
    """

    def __init__(self, robot: Robot, joint_map: JointMap, setup: _Setup, control: ControlSettings):
        nq, nv, n = robot.nq, robot.nv, len(joint_map)
        K = setup.n_periods
        self.model, self.data, self.plant = robot.model, setup.data, setup.plant
        self.n, self.dt = n, setup.dt
        self.lim, self.neg_lim = setup.limits, -setup.limits
        self.skip_redundant_aba = control.skip_redundant_aba
        idx = joint_map.index
        self.idx, self.sign, self.off = idx, joint_map.sign, joint_map.offset_rad
        self.ident = joint_map.is_identity
        # Driven joints as a slice when they are contiguous in v (cheaper than fancy indexing).
        contiguous = n > 0 and np.array_equal(idx, np.arange(idx[0], idx[0] + n))
        self.sel = slice(int(idx[0]), int(idx[0]) + n) if contiguous else idx
        self.sel_v = slice(nv + int(idx[0]), nv + int(idx[0]) + n) if contiguous else idx + nv
        # State x = [q; v] and reference x_ref = [q_ref; v_ref] in one buffer each: one store, one subtract.
        self.x = np.concatenate([setup.q0, setup.qd0])
        self.q, self.v = self.x[:nq], self.x[nq:]
        self.x_ref = np.concatenate([self.q, np.zeros(nv)])
        self.gains = np.concatenate([setup.kp, setup.kd])
        self.err = np.empty(nq + nv)
        self.err_q, self.err_v = self.err[:nq], self.err[nq:]
        self.a_ff = np.zeros(nv)
        self.a_ref = np.empty(nv)
        self.tau_app = np.empty(nv)
        self.X = np.empty((K, nq + nv))
        self.TAU = np.empty((K, nv))
        self.TH = np.empty((K, n))
        self.THD = np.empty((K, n))
        # Periods in which some push can act (the plant checks the time of every substep).
        self.push_tick = [False] * K
        for p in setup.pushes:
            k0 = max(0, int(math.floor(p.t_start_s * control.rate_hz)))
            k1 = min(K, int(math.ceil(p.t_end_s * control.rate_hz)) + 1)
            for k in range(k0, k1):
                self.push_tick[k] = True

        self.period = self._period_step()

    def theta_R(self) -> np.ndarray:
        """The realised angles of the driven DOFs, canonical coordinates [rad] (a fresh array)."""
        q, idx = self.q, self.idx
        return q[idx] if self.ident else self.sign * (q[idx] - self.off)

    def _period_step(self) -> Callable[[int, PlanSource], None]:
        """The function that runs control period ``k``: log the state, ask the plan source, apply the control law,
        advance the plant (a closure over the buffers: the loop runs it 420 times per simulated second)."""
        x, q, v, n, dt = self.x, self.q, self.v, self.n, self.dt
        X, TAU, TH, THD = self.X, self.TAU, self.TH, self.THD
        x_ref, a_ff, sel, sel_v = self.x_ref, self.a_ff, self.sel, self.sel_v
        err, err_q, err_v, gains, a_ref, tau_app = self.err, self.err_q, self.err_v, self.gains, self.a_ref, \
            self.tau_app
        idx, sign, off, ident = self.idx, self.sign, self.off, self.ident
        lim, neg_lim, skip, push_tick = self.lim, self.neg_lim, self.skip_redundant_aba, self.push_tick
        model, data, advance = self.model, self.data, self.plant.advance
        rnea, subtract, multiply, minimum, maximum, add = (pin.rnea, np.subtract, np.multiply, np.minimum,
                                                           np.maximum, np.add)

        def period(k: int, planner: PlanSource) -> None:
            X[k] = x
            theta_R = q[idx] if ident else sign * (q[idx] - off)
            try:
                sample = planner.step(theta_R)
                th, thd, thdd = sample.theta, sample.theta_dot, sample.theta_ddot
            except (ValueError, RuntimeError) as exc:
                off_plan = np.abs(theta_R - TH[k - 1]) if k else np.zeros(n)
                if not (np.all(np.isfinite(off_plan)) and np.all(off_plan < _OFF_PLAN_RAD)):
                    raise PlantDivergedError(_diverged(k * dt,
                                                       float(np.max(np.nan_to_num(off_plan, nan=np.inf))))) from exc
                raise
            if k == 0:
                for name, arr in (("theta", th), ("theta_dot", thd), ("theta_ddot", thdd)):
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
            add(a_ref, a_ff, out=a_ref)
            tau = rnea(model, data, q, v, a_ref)
            TAU[k] = tau
            minimum(tau, lim, out=tau_app)
            maximum(tau_app, neg_lim, out=tau_app)
            exact = skip and tau_app.tobytes() == tau.tobytes()
            advance(q, v, tau_app, k * dt, qdd0=a_ref if exact else None, push_possible=push_tick[k])

        return period


def _result(robot: Robot, joint_map: JointMap, control: ControlSettings, setup: _Setup, loop: _Loop,
            wall_s: float) -> SimulationResult:
    """The logs of a finished loop as a :class:`SimulationResult` (raising when the run diverged)."""
    nq, K, dt, lim = robot.nq, setup.n_periods, setup.dt, setup.limits
    X, TAU, TH = loop.X, loop.TAU, loop.TH
    if not np.all(np.isfinite(X)):
        raise PlantDivergedError(_diverged(float(np.argmax(~np.all(np.isfinite(X), axis=1))) * dt, math.inf))
    Q, V = X[:, :nq], X[:, nq:]
    bad = ~(np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(TAU), axis=1) & np.all(np.isfinite(TH), axis=1))
    if bad.any() or not np.all(np.isfinite(loop.q)):
        k_bad = int(np.argmax(bad)) if bad.any() else K
        raise RobotError(f"simulation diverged: non-finite state, torque or planner output at t = {k_bad * dt:.4f} s "
                         f"(period {k_bad}); lower the gains, raise substeps or check the planner")
    abs_tau = np.abs(TAU)
    sat = abs_tau > lim
    report = SaturationReport(joint_names=robot.joint_names, limit_nm=read_only(lim),
                              peak_abs_tau_nm=read_only(abs_tau.max(axis=0)),
                              saturated_time_s=read_only(sat.sum(axis=0) * dt))
    if report.any_saturated:  # stacklevel 3: the line that called simulate
        warnings.warn(f"torque saturation: {report.summary()}", TorqueSaturationWarning, stacklevel=3)
    tau_full = np.clip(TAU, -lim, lim)
    ro = read_only
    return SimulationResult(
        dofs=joint_map.dofs, time_s=ro(np.arange(K) * dt), q_desired=ro(TH), qd_desired=ro(loop.THD),
        q_real=ro(joint_map.from_q(Q)), qd_real=ro(joint_map.rate_from_v(V)), tau=ro(tau_full[:, joint_map.index]),
        q=ro(Q), qd=ro(V), tau_full=ro(tau_full), q_final=ro(loop.q.copy()), qd_final=ro(loop.v.copy()),
        saturation=report, rate_hz=float(control.rate_hz), substeps=int(control.substeps),
        integrator=control.integrator, kp=ro(setup.kp), kd=ro(setup.kd), pushes=setup.pushes, wall_time_s=wall_s)


def simulate(robot: Robot, joint_map: JointMap, planner: PlanSource, *, duration_s: float,
             control: ControlSettings = DEFAULT_CONTROL, pushes=(), q0=None, qd0=None,
             progress: Callable[[float, float], None] | None = None) -> SimulationResult:
    """Closed-loop computed-torque control of ``robot`` following ``planner`` (see :mod:`robots.control`).

    Parameters
    ----------
    robot : Robot
        The robot, fixed at its root.
    joint_map : JointMap
        The driven DOFs (canonical names) and their URDF joints; checked against ``robot``.
    planner : PlanSource
        Called once per control period with theta_R, shape (n,); returns the reference.
    duration_s : float
        Simulated time [s]; :math:`K = \\mathrm{round}(T f)` control periods.
    control : ControlSettings
        Rate, gains, torque limits and integration (default :data:`DEFAULT_CONTROL`).
    pushes : iterable of Push
        External forces (world frame) on named frames over time windows.
    q0, qd0 : array-like, shape (nq,), (nv,), optional
        Initial state (default: the zero posture, at rest).
    progress : callable(t_s, duration_s), optional
        Called about once per simulated second and at the end.

    Returns
    -------
    SimulationResult
        The logs of the run and the settings it used.

    Raises
    ------
    RobotError
        A map for another robot, bad gains or limits, a plan source of the wrong rate or output shape, an unknown
        push frame, or a run that diverged (:class:`PlantDivergedError`: non-finite state).

    Warns
    -----
    TorqueSaturationWarning
        When any commanded torque exceeded its limit.
    """
    setup = _setup(robot, joint_map, planner, duration_s, control, pushes, q0, qd0)
    loop = _Loop(robot, joint_map, setup, control)
    K, dt = setup.n_periods, setup.dt
    progress_every = max(1, int(round(control.rate_hz)))
    planner.reset(loop.theta_R())
    t_wall = time.perf_counter()
    for k in range(K):
        loop.period(k, planner)
        if progress is not None and (k + 1) % progress_every == 0:
            progress((k + 1) * dt, K * dt)
    wall = time.perf_counter() - t_wall
    if progress is not None and K % progress_every:
        progress(K * dt, K * dt)
    return _result(robot, joint_map, control, setup, loop, wall)
