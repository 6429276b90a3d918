"""What the controller follows: the plan source it asks once per control period, and two simple ones."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from robots.models import RobotError
from tfs.params import CONTROL_RATE_HZ
from tfs.plan_sample import PlanSample

__all__ = ["HoldPlanner", "PlanSource", "TimeIndexedPlanner"]


@runtime_checkable
class PlanSource(Protocol):
    """What the controller asks for once per control period (the TFS plugs in here).

    ``reset(theta_R0)`` is called once with the initial realised angles, shape (n,) [rad]. ``step(theta_R)`` is
    called at the start of every period with the realised angles of the driven DOFs in canonical coordinates,
    shape (n,) [rad] (a fresh array), and returns a :class:`tfs.plan_sample.PlanSample` whose ``theta``,
    ``theta_dot``, ``theta_ddot`` have shape (n,) ([rad], [rad/s], [rad/s^2]): the reference held over that
    period. The returned arrays are copied into the logs before the next call, so a plan source may return views
    of its own buffers. A plan source that samples at a fixed rate says so in a ``rate_hz`` attribute, which
    :func:`robots.control.simulate` checks against the control rate.
    """

    def reset(self, theta_R0: np.ndarray) -> None:
        """Start over from the realised angles ``theta_R0`` [rad], shape (n,)."""

    def step(self, theta_R: np.ndarray) -> PlanSample:
        """The reference held over the period that starts now (class docstring)."""


class TimeIndexedPlanner:
    """Replays sampled references, one row per control period (ignores theta_R; holds the last row at the end).

    Parameters
    ----------
    theta : array-like, shape (n_steps, n)
        Desired angles at :math:`t_k = k / f` with :math:`f` = ``rate_hz`` [rad].
    theta_d, theta_dd : array-like, shape (n_steps, n), optional
        Velocities [rad/s] and accelerations [rad/s^2]; default: central differences of ``theta``
        (``numpy.gradient``) at ``rate_hz``.
    rate_hz : float
        Sample rate of the rows [Hz]; must equal the controller's rate (checked by :func:`simulate`).

    Raises
    ------
    RobotError
        When the rows are not finite or their shapes differ.
    """

    def __init__(self, theta, theta_d=None, theta_dd=None, *, rate_hz: float = CONTROL_RATE_HZ):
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
        self._rows = [PlanSample(theta=theta[k], theta_dot=theta_d[k], theta_ddot=theta_dd[k])
                      for k in range(theta.shape[0])]
        self._hold = PlanSample(theta=theta[-1], theta_dot=np.zeros(theta.shape[1]),
                                theta_ddot=np.zeros(theta.shape[1]))
        self._k = 0

    @property
    def n_dofs(self) -> int:
        """Number of DOFs n."""
        return self._hold.theta.shape[0]

    def reset(self, theta_R0: np.ndarray) -> None:
        """Rewind to the first row (``theta_R0`` is ignored)."""
        self._k = 0

    def step(self, theta_R: np.ndarray) -> PlanSample:
        """The next row; after the last row: hold its angle at rest."""
        k = self._k
        self._k = k + 1
        rows = self._rows
        return rows[k] if k < len(rows) else self._hold


class HoldPlanner:
    """Holds the initial angles (or ``theta``) at rest: the trivial plan source (posture control, timing).

    Parameters
    ----------
    theta : array-like, shape (n,), optional
        The angles to hold [rad]; default: the realised angles at :meth:`reset`.
    """

    def __init__(self, theta=None):
        self._theta = None if theta is None else np.array(theta, dtype=float)
        self._out = None

    def reset(self, theta_R0: np.ndarray) -> None:
        """Latch ``theta`` (default: ``theta_R0``), zero velocity and acceleration."""
        th = np.array(theta_R0, dtype=float) if self._theta is None else self._theta
        self._out = PlanSample(theta=th, theta_dot=np.zeros_like(th), theta_ddot=np.zeros_like(th))

    def step(self, theta_R: np.ndarray) -> PlanSample:
        """The latched reference."""
        return self._out
