"""Coupling terms of eq. 1: obstacle repulsion in joint space, and running a plan with a coupling.

The coupling term C [rad/s] enters eq. 1 beside the feedback (:mod:`tfs.dynamics`)::

    v_i' = tau_i * a(x_i) * (-v_i + beta*(G - x_i) + mu*(theta_R - theta) + C)

A constant C moves every primitive's equilibrium by C / beta, so the plan bends by about C / beta [rad] while the
term acts, and returns to the learned movement once it stops: the goal stays the attractor. Every term here is
bounded, |C| <= ``strength_rad_per_s``, which is what the input-to-state bound of :mod:`proofs.coupling` needs.

:class:`JointObstacle` is a ball in the space of some DOFs: inside an influence shell around it, C pushes the
plan radially outwards, with a magnitude that rises smoothly (C^1) from 0 at the shell's outer edge to
``strength_rad_per_s`` at the ball's surface and stays there inside. :func:`coupled_replay` steps a model's
:class:`tfs.replay.Planner` with a coupling evaluated on the plan once per period (no robot: theta_R is the plan
at the start of the period, a sampled robot that tracks exactly). Cartesian obstacles around the hand, through
the robot's kinematics, are in :mod:`robots.obstacle`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .model import MovementModel
from .replay import Plan, Planner, ReplayError

__all__ = ["JointObstacle", "repulsion_profile", "coupled_replay"]


def repulsion_profile(distance, influence):
    """The magnitude profile of a repulsion, in [0, 1]: 1 at or inside the surface, ``(1 - s/influence)^2``
    at distance s from it, 0 beyond ``influence`` (C^1 at the edge).

    Parameters
    ----------
    distance : float or ndarray
        Distance from the obstacle's surface (negative inside) [rad or m].
    influence : float
        Width of the shell in which the repulsion acts (> 0), same unit.

    Returns
    -------
    float or ndarray
        The profile value(s).
    """
    r = np.clip(1.0 - np.asarray(distance, dtype=float) / influence, 0.0, 1.0)
    return r * r


@dataclass(frozen=True)
class JointObstacle:
    """A ball of joint postures to keep away from, in the space of some DOFs of a model.

    Attributes
    ----------
    dofs : tuple of int
        The DOF indices that span the ball's space.
    centre_rad : tuple of float
        Its centre in those DOFs [rad] (absolute angles).
    radius_rad : float
        Its radius [rad] (>= 0).
    influence_rad : float
        Width of the shell around it in which the repulsion acts [rad] (> 0).
    strength_rad_per_s : float
        |C| at and inside the surface [rad/s] (> 0): the plan bends by up to about strength / beta [rad].
    n_dofs : int
        D, the model's DOF count (the length of C).
    """

    dofs: tuple
    centre_rad: tuple
    radius_rad: float
    influence_rad: float
    strength_rad_per_s: float
    n_dofs: int

    def __post_init__(self) -> None:
        dofs, centre = tuple(int(d) for d in self.dofs), tuple(float(c) for c in self.centre_rad)
        if not dofs or len(set(dofs)) != len(dofs) or not all(0 <= d < self.n_dofs for d in dofs):
            raise ReplayError(f"obstacle dofs must be distinct indices below {self.n_dofs}, got {self.dofs!r}")
        if len(centre) != len(dofs) or not all(math.isfinite(c) for c in centre):
            raise ReplayError(f"obstacle centre needs {len(dofs)} finite angles [rad], got {self.centre_rad!r}")
        for name, lo in (("radius_rad", 0.0), ("influence_rad", None), ("strength_rad_per_s", None)):
            v = float(getattr(self, name))
            if not math.isfinite(v) or (v < lo if lo is not None else v <= 0):
                raise ReplayError(f"obstacle {name} must be a finite number {'>= 0' if lo is not None else '> 0'}, "
                                  f"got {getattr(self, name)!r}")
        object.__setattr__(self, "dofs", dofs)
        object.__setattr__(self, "centre_rad", centre)

    def clearance_rad(self, theta) -> np.ndarray:
        """Distance of postures from the ball's surface [rad] (negative inside).

        Parameters
        ----------
        theta : array_like, shape (..., D)
            Postures [rad].

        Returns
        -------
        ndarray, shape (...)
            |theta[dofs] - centre| - radius.
        """
        th = np.asarray(theta, dtype=float)[..., list(self.dofs)]
        return np.linalg.norm(th - np.asarray(self.centre_rad), axis=-1) - self.radius_rad

    def __call__(self, theta) -> np.ndarray:
        """The coupling term at posture ``theta`` (D,) [rad]: C (D,) [rad/s], radial, |C| <= strength.

        Parameters
        ----------
        theta : array_like, shape (D,)
            The posture [rad].

        Returns
        -------
        ndarray, shape (D,)
            C [rad/s] (0 on the DOFs outside the ball's space, and outside the shell).
        """
        th = np.asarray(theta, dtype=float)
        d = th[list(self.dofs)] - np.asarray(self.centre_rad)
        r = float(np.linalg.norm(d))
        out = np.zeros(self.n_dofs)
        if r == 0.0:  # at the centre the direction is undefined: no push (a measure-zero posture)
            return out
        mag = self.strength_rad_per_s * float(repulsion_profile(r - self.radius_rad, self.influence_rad))
        out[list(self.dofs)] = mag * d / r
        return out


def coupled_replay(model: MovementModel, coupling: Callable[[np.ndarray], np.ndarray], *,
                   rate_hz: float | None = None, duration_s: float | None = None, policy: str = "timed") -> Plan:
    """Replay ``model`` with a coupling term evaluated on the plan at the start of every period.

    Parameters
    ----------
    model : MovementModel
        The model.
    coupling : callable
        ``coupling(theta) -> C``: posture (D,) [rad] to the coupling term (D,) [rad/s] (e.g. a
        :class:`JointObstacle`).
    rate_hz : float, optional
        The rate [Hz] (default the model's).
    duration_s : float, optional
        How long [s] (default the model's duration).
    policy : {"timed", "triggered"}
        The sub-goal policy.

    Returns
    -------
    tfs.replay.Plan
        The coupled plan (``segment`` and ``switch_times_s`` as :func:`tfs.replay.replay` gives them).
    """
    planner = Planner(model, rate_hz=rate_hz, policy=policy)
    rate = planner.rate_hz
    T = model.duration_s if duration_s is None else float(duration_s)
    if not (math.isfinite(T) and T >= 0):
        raise ReplayError(f"duration_s must be a finite time >= 0 [s], got {duration_s!r}")
    n = int(round(T * rate))
    rows = [(planner.theta, planner.theta_dot, planner._theta_ddot.copy(), planner.segment)]
    for _ in range(n):
        c = np.asarray(coupling(planner.theta), dtype=float)
        if c.shape != (model.n_dofs,) or not np.all(np.isfinite(c)):
            raise ReplayError(f"the coupling must return {model.n_dofs} finite values [rad/s], got {c!r}")
        s = planner.step(None, coupling=c)
        rows.append((s.theta, s.theta_dot, s.theta_ddot, planner.segment))
    cols = [np.array([r[i] for r in rows]) for i in range(3)]
    return Plan(time_s=np.arange(len(rows)) / rate, theta=cols[0], theta_dot=cols[1], theta_ddot=cols[2],
                segment=np.array([r[3] for r in rows], dtype=int), joint_names=model.joint_names,
                switch_times_s=tuple(np.array(s) for s in planner._switches))
