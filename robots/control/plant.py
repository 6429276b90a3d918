"""The plant: the robot's rigid-body model integrated with the torque held, under external pushes.

Forward dynamics is Pinocchio's articulated-body algorithm (``pinocchio.aba``); a push enters it as ``fext``, one
spatial force per joint in the joint's local frame. Two integrators (:data:`INTEGRATORS`):

``"semi_implicit_euler"``
    first order and symplectic, one aba call per step:

    .. math:: v_{k+1} = v_k + h\\,\\ddot q(q_k, v_k), \\qquad q_{k+1} = q_k + h\\,v_{k+1}

``"rk4"``
    the classical fourth-order Runge-Kutta method with the torque held, four aba calls per step.

:class:`Plant` is the one implementation of both: the closed loop of :func:`robots.control.simulate` and
:func:`integrate_held_torque` (the open loop the convergence test measures) step through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots.models import Robot, RobotError

__all__ = ["INTEGRATORS", "Plant", "Push", "external_forces", "integrate_held_torque", "semi_implicit_euler_step"]

INTEGRATORS = ("semi_implicit_euler", "rk4")


def _vec3(name, value) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise RobotError(f"{name} must be a finite 3-vector, got {value!r}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True)
class Push:
    """An external force on a frame over a time window (e.g. the paper's 80 N on the wrist, Figure 6).

    Parameters
    ----------
    frame : str
        Frame name (link or joint) of the robot; the force acts at the frame's origin.
    force_n : array-like, shape (3,)
        Force in the world frame [N] (80 N downward on human.urdf: ``(0, -80, 0)``).
    t_start_s, t_end_s : float
        The force acts for ``t_start_s <= t < t_end_s`` [s].

    Raises
    ------
    RobotError
        For an empty frame name, a force that is not a finite 3-vector, or an empty or infinite window.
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


class _PushForces:
    """Evaluates pushes as Pinocchio ``fext`` (local joint frames) for a given q and t.

    A world force :math:`F` at the origin of a frame attached to joint :math:`i`, at :math:`r` (joint-frame
    coordinates, the frame's placement), is the local spatial force

    .. math:: f = R_i^T F, \\qquad n = r \\times f, \\qquad (f; n) = [I; [r]_\\times]\\, R_i^T F.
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

    Parameters
    ----------
    robot : Robot
        The robot the pushes act on.
    q : array-like, shape (nq,)
        Configuration [rad] (it places the frames).
    pushes : iterable of Push
        The pushes; those active at ``t_s`` count.
    t_s : float
        Time [s].

    Returns
    -------
    pinocchio.StdVec_Force
        Length njoints; all zero when no push is active.
    """
    pf = _PushForces(robot, tuple(pushes))
    out = pf(np.asarray(q, dtype=float), t_s)
    return pf.fext if out is None else out


def semi_implicit_euler_step(q: np.ndarray, v: np.ndarray, qdd: np.ndarray, h: float, tmp: np.ndarray) -> None:
    """One semi-implicit Euler step in place: ``v += h qdd``, then ``q += h v`` (with the new ``v``).

    Parameters
    ----------
    q, v : ndarray, shape (nv,)
        Configuration [rad] and velocity [rad/s], updated in place.
    qdd : ndarray, shape (nv,)
        Acceleration at the start of the step [rad/s^2].
    h : float
        Step [s].
    tmp : ndarray, shape (nv,)
        Scratch buffer (no allocation per step).
    """
    np.multiply(qdd, h, out=tmp)
    v += tmp
    np.multiply(v, h, out=tmp)
    q += tmp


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


class Plant:
    """The robot's forward dynamics, stepped ``substeps`` times over one interval with the torque held.

    Parameters
    ----------
    robot : Robot
        The rigid-body model.
    pushes : tuple of Push
        External forces, evaluated at each stage's time and configuration.
    integrator : str
        One of :data:`INTEGRATORS`.
    substeps : int
        Steps per call of :meth:`advance`.
    h : float
        Step [s].
    data : pinocchio.Data, optional
        Workspace of the aba calls (default: a new one).
    """

    def __init__(self, robot: Robot, pushes: tuple[Push, ...], *, integrator: str, substeps: int, h: float,
                 data=None):
        if integrator not in INTEGRATORS:
            raise RobotError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        self.model = robot.model
        self.data = robot.model.createData() if data is None else data
        self.push_forces = _PushForces(robot, tuple(pushes)) if pushes else None
        self.rk4 = integrator == "rk4"
        self.substeps = int(substeps)
        self.h = h
        self._tmp = np.empty(robot.nv)
        self._one_euler_step = not self.rk4 and self.substeps == 1

    def advance(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, t0_s: float, *, qdd0: np.ndarray | None = None,
                push_possible: bool = True) -> None:
        """Integrate from ``t0_s`` over ``substeps`` steps with ``tau`` held, updating ``q`` and ``v`` in place.

        Parameters
        ----------
        q, v : ndarray, shape (nv,)
            State at ``t0_s`` [rad], [rad/s]; the state at ``t0_s + substeps h`` on return.
        tau : ndarray, shape (nv,)
            Held joint torque [N m].
        t0_s : float
            Start time, for the push windows [s].
        qdd0 : ndarray, shape (nv,), optional
            The acceleration at the start when it is known exactly without aba (the computed-torque loop's
            :math:`a_{ref}` when the torque was not clipped: ``aba(q, v, rnea(q, v, a)) = a``); used only when
            no push acts at ``t0_s``.
        push_possible : bool
            False when no push can act in this interval (skips evaluating them, semi-implicit Euler only).
        """
        if self._one_euler_step and qdd0 is not None and not push_possible:  # the closed loop's common case
            semi_implicit_euler_step(q, v, qdd0, self.h, self._tmp)
            return
        model, data, pf, h = self.model, self.data, self.push_forces, self.h
        for s in range(self.substeps):
            ts = t0_s + s * h
            if self.rk4:
                a0 = qdd0 if (s == 0 and qdd0 is not None and (pf is None or pf(q, ts) is None)) else None
                q_new, v_new = _rk4_step(model, data, q, v, tau, h, pf, ts, a0)
                q[:] = q_new
                v[:] = v_new
                continue
            fext = pf(q, ts) if pf is not None and push_possible else None
            if s == 0 and qdd0 is not None and fext is None:
                acc = qdd0
            elif fext is None:
                acc = pin.aba(model, data, q, v, tau)
            else:
                acc = pin.aba(model, data, q, v, tau, fext)
            semi_implicit_euler_step(q, v, acc, h, self._tmp)


def integrate_held_torque(robot: Robot, q, qd, tau, *, duration_s: float, steps: int,
                          integrator: str = "semi_implicit_euler", pushes=(), t0_s: float = 0.0):
    """Integrate the plant with a constant torque (the zero-order hold of one control period, or longer).

    The same :class:`Plant` the closed loop of :func:`robots.control.simulate` steps.

    Parameters
    ----------
    robot : Robot
        The rigid-body model.
    q, qd : array-like, shape (nq,), (nv,)
        Initial state [rad], [rad/s].
    tau : array-like, shape (nv,)
        Held joint torque [N m].
    duration_s : float
        Integration time [s].
    steps : int
        Number of equal steps.
    integrator : str
        One of :data:`INTEGRATORS`.
    pushes : iterable of Push
        External forces (evaluated at each stage's time and configuration).
    t0_s : float
        Start time, for the push windows [s].

    Returns
    -------
    q, qd : ndarray, shapes (nq,), (nv,)
        The final state (new arrays).

    Raises
    ------
    RobotError
        For an unknown integrator, ``steps < 1`` or a non-positive duration.
    """
    if integrator not in INTEGRATORS:
        raise RobotError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    if int(steps) < 1 or not duration_s > 0:
        raise RobotError(f"need steps >= 1 and duration_s > 0, got {steps!r}, {duration_s!r}")
    q = np.array(q, dtype=float)
    v = np.array(qd, dtype=float)
    plant = Plant(robot, tuple(pushes), integrator=integrator, substeps=int(steps), h=float(duration_s) / int(steps))
    plant.advance(q, v, np.array(tau, dtype=float), t0_s)
    return q, v
