"""One sample of a plan: what a plan source hands the controller for one control period.

Light on purpose (numpy only), so that a controller (``robots.control``) can name it without loading the stepper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PlanSample"]


@dataclass(frozen=True)
class PlanSample:
    """The plan at one instant, each of shape (D,) (absolute joint angles).

    Returned by :meth:`tfs.replay.Planner.step` (the plan at the end of the period) and by the plan sources of
    ``robots.control`` (the reference held over the period).

    Parameters
    ----------
    theta : ndarray, shape (D,)
        Planned angles [rad].
    theta_dot : ndarray, shape (D,)
        Planned velocities [rad/s].
    theta_ddot : ndarray, shape (D,)
        Planned accelerations [rad/s^2].
    """

    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
