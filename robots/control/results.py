"""What a closed-loop run returns: the logs, the torque monitoring, and the errors and warnings of a run."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from robots.models import RobotError

from .plant import Push

__all__ = ["PlantDivergedError", "SaturationReport", "SimulationResult", "TorqueSaturationWarning"]


class TorqueSaturationWarning(UserWarning):
    """Commanded torques exceeded the limits and were clipped (details in ``SimulationResult.saturation``)."""


class PlantDivergedError(RobotError):
    """The simulated robot left any usable state (pushed too hard, or controlled too coarsely)."""


def read_only(a) -> np.ndarray:
    """``a`` as an array that cannot be written (results are values)."""
    a = np.asarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True, eq=False)
class SaturationReport:
    """Torque monitoring over a run (the paper: "joint torques monitored and limited").

    Parameters
    ----------
    joint_names : tuple of str, length nv
        The robot's joints.
    limit_nm : ndarray, shape (nv,)
        Torque limits used [N m].
    peak_abs_tau_nm : ndarray, shape (nv,)
        Peak |commanded torque| before clipping [N m].
    saturated_time_s : ndarray, shape (nv,)
        Time during which the command exceeded the limit [s].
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
        """One clause per saturated joint (or ``'no saturation'``)."""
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

    Parameters
    ----------
    dofs : tuple of str, length n
        Driven canonical DOFs (the column order below).
    time_s : ndarray, shape (K,)
        :math:`t_k = k / f` with :math:`f` = ``rate_hz`` [s].
    q_desired, qd_desired : ndarray, shape (K, n)
        Plan output theta, theta_d (canonical) [rad], [rad/s].
    q_real, qd_real : ndarray, shape (K, n)
        Realised theta_R and its rate (canonical) [rad], [rad/s].
    tau : ndarray, shape (K, n)
        Applied (clipped) torque of the driven URDF joints, URDF sign [N m].
    q, qd : ndarray, shape (K, nq)
        Full configuration and velocity [rad], [rad/s].
    tau_full : ndarray, shape (K, nv)
        Applied torque of every joint [N m].
    q_final, qd_final : ndarray, shape (nq,)
        State at :math:`t = K / f`.
    saturation : SaturationReport
        Torque monitoring.
    rate_hz, substeps, integrator, kp, kd, pushes
        The settings used (kp, kd: shape (nv,)).
    wall_time_s : float
        Wall-clock time of the loop [s].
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
        """``q_real - q_desired``, shape (K, n) [rad]."""
        return self.q_real - self.q_desired
