"""The trainer's error and its hyper-parameters (:class:`TrainerSettings`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import settings_kwargs

__all__ = ["TrainerError", "TrainerSettings", "DEFAULT_TRAINER"]


class TrainerError(ValueError):
    """A recording or reference that cannot be compared; the message says why and what to do."""


@dataclass(frozen=True, kw_only=True)
class TrainerSettings:
    """Hyper-parameters of the fixed representation and of the learned direction.

    How they were chosen is in ``docs/measurements/trainer.md``.

    Parameters
    ----------
    n_grid : int
        Samples of normalised time per segment (at least 25).
    nominal_s : float
        Every segment is mapped onto a movement of this duration for the primitive bank [s].
    ridge_rel : float
        Tikhonov weight of the per-segment fit, relative to the mean squared regressor [-].
    velocity_weight : float
        Weight of the velocity (in normalised time) in the fit target [-].
    min_segment_s : float
        Shortest segment of a cut at the speed minima [s].
    eps_rel : float
        Gain of the primitives relative to the goal, :math:`\\epsilon = \\epsilon_{rel} G^2` (scale-invariant).
    l2 : float
        Regularisation of the learned direction (logistic regression on the z-scored features).
    speed_free : bool
        Normalise the person's speed: the timing features are the log segment durations minus their mean over
        the segments (the share of each segment is kept, the overall duration is not a deviation).
    posture_free : bool
        Normalise the person's posture: the start posture is not a feature (its z-scores are 0).
    range_free : bool
        Normalise the person's range of motion: goals and shape are divided by the RMS goal displacement of the
        execution (a smaller range is then no deviation, only its distribution over DOFs and segments).
    """

    n_grid: int = 101
    nominal_s: float = 1.0
    ridge_rel: float = 1e-3
    velocity_weight: float = 0.1
    min_segment_s: float = 0.3
    eps_rel: float = 0.005
    l2: float = 3.0
    speed_free: bool = False
    posture_free: bool = False
    range_free: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.n_grid, bool) or not isinstance(self.n_grid, int) or self.n_grid < 25:
            raise TrainerError(f"TrainerSettings.n_grid must be an int >= 25, got {self.n_grid!r}")
        for name in ("nominal_s", "min_segment_s", "eps_rel", "l2"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
                raise TrainerError(f"TrainerSettings.{name} must be a positive number, got {v!r}")
        for name in ("ridge_rel", "velocity_weight"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
                raise TrainerError(f"TrainerSettings.{name} must be a number >= 0, got {v!r}")

        for name in ("speed_free", "posture_free", "range_free"):
            if not isinstance(getattr(self, name), bool):
                raise TrainerError(f"TrainerSettings.{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        """The settings as a JSON object (field name to value)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, data: dict) -> "TrainerSettings":
        """Settings from a JSON object (:meth:`to_dict`).

        Parameters
        ----------
        data : dict
            Field name to value; missing fields keep their defaults.

        Returns
        -------
        TrainerSettings

        Raises
        ------
        TrainerError
            Not an object, an unknown key, or a value out of range.
        """
        return cls(**settings_kwargs(cls, data, what="trainer setting", error=TrainerError))


DEFAULT_TRAINER = TrainerSettings()
"""The settings every reference of the benchmark and the CLI uses."""
