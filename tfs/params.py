"""Parameters of the trajectory formation system (Ijspeert, Nakanishi & Schaal 2001, §2.1).

One frozen, validated value holds every constant of eqs. (1)-(4). The paper's values are the defaults.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np


class ParameterError(ValueError):
    """A TFS parameter is out of its valid range."""


def _check_positive_finite(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(f"TFSParams.{name} must be a real number, got {value!r} ({type(value).__name__})")
    if not math.isfinite(value):
        raise ParameterError(f"TFSParams.{name} must be finite, got {value!r}")
    if value <= 0.0:
        raise ParameterError(f"TFSParams.{name} must be > 0, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class TFSParams:
    """Constants of the TFS primitives, eq. (1).

    Attributes
    ----------
    n_primitives : int
        N, primitives per degree of freedom (paper: 20).
    gamma : float
        Constant part of the gain ``gamma + x**2 / (G**2 + eps)`` [dimensionless] (paper: 0.005).
    eps : float
        Regulariser of the gain's denominator [rad^2] (paper: 0.005).
    beta : float
        Spring constant towards the goal [1/s] (paper: 4.0).
    mu : float
        Feedback gain on the tracking error ``theta_R - theta`` [1/s] (paper: 3.0).
    tau_min, tau_max : float
        Time constants of the slowest and fastest primitive [1/s] (paper: 15 and 2000);
        ``tau_i = tau_min * (tau_max / tau_min) ** ((i - 1) / (N - 1))``.
    """

    n_primitives: int = 20
    gamma: float = 0.005
    eps: float = 0.005
    beta: float = 4.0
    mu: float = 3.0
    tau_min: float = 15.0
    tau_max: float = 2000.0

    def __post_init__(self) -> None:
        n = self.n_primitives
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ParameterError(f"TFSParams.n_primitives must be an integer, got {n!r}")
        if n < 1:
            raise ParameterError(f"TFSParams.n_primitives must be >= 1, got {n}")
        for name in ("gamma", "eps", "beta", "tau_min", "tau_max"):
            _check_positive_finite(name, getattr(self, name))
        mu = self.mu
        if isinstance(mu, bool) or not isinstance(mu, (int, float, np.floating, np.integer)) or not math.isfinite(mu):
            raise ParameterError(f"TFSParams.mu must be a finite real number, got {mu!r}")
        if mu < 0.0:
            raise ParameterError(f"TFSParams.mu must be >= 0 (0 disables the feedback), got {mu!r}")
        if self.tau_min > self.tau_max:
            raise ParameterError(
                f"TFSParams.tau_min ({self.tau_min}) must not exceed tau_max ({self.tau_max}); swap them"
            )
        if n == 1 and self.tau_min != self.tau_max:
            raise ParameterError(
                "TFSParams with n_primitives=1 needs tau_min == tau_max (one time constant), "
                f"got tau_min={self.tau_min}, tau_max={self.tau_max}"
            )

    @property
    def tau(self) -> np.ndarray:
        """Time constants tau_i, shape (N,), [1/s], log-spaced from tau_min to tau_max."""
        n = self.n_primitives
        if n == 1:
            return np.array([float(self.tau_min)])
        i = np.arange(n, dtype=float)
        tau = self.tau_min * (self.tau_max / self.tau_min) ** (i / (n - 1))
        tau[-1] = self.tau_max  # the power rounds it (2000.0000000000002): the bank spans exactly [tau_min, tau_max]
        return tau

    def time_scaled(self, speed: float) -> "TFSParams":
        """Parameters of the same system run ``speed`` times faster (speed > 1: faster).

        For an autonomous system, scaling time by ``speed`` scales every rate constant: tau, beta and mu.
        """
        _check_positive_finite("time_scaled(speed)", speed)
        return replace(
            self,
            beta=self.beta * speed,
            mu=self.mu * speed,
            tau_min=self.tau_min * speed,
            tau_max=self.tau_max * speed,
        )

    def to_dict(self) -> dict:
        """The parameters as a JSON-ready dict (``n_primitives`` an int, the rest floats)."""
        return {k: (int(v) if k == "n_primitives" else float(v)) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> "TFSParams":
        """Parameters from :meth:`to_dict`'s form; an unknown or missing key raises :class:`ParameterError`."""
        return cls(**settings_kwargs(cls, data, what="TFS parameter", error=ParameterError))


def settings_kwargs(cls, data, *, what: str, error: type[Exception]) -> dict:
    """The keyword arguments of the settings dataclass ``cls`` read from a JSON object ``data``, or ``error``
    naming ``what`` (e.g. ``'fit setting'``) when it is not an object or has keys ``cls`` does not know."""
    if not isinstance(data, dict):
        raise error(f"{what}s must be a JSON object, got {type(data).__name__}")
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(data) - known)
    if unknown:
        raise error(f"unknown {what}(s) {unknown}; known: {sorted(known)}")
    return dict(data)


def validate_rate_hz(rate_hz, *, error: type[Exception] = ValueError, name: str = "rate_hz") -> float:
    """``rate_hz`` as a positive finite float [Hz], or ``error`` naming the input."""
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number in Hz, got {rate_hz!r}") from None
    if not math.isfinite(rate) or rate <= 0:
        raise error(f"{name} must be a positive finite rate in Hz, got {rate_hz!r}")
    return rate


@dataclass(frozen=True, kw_only=True)
class ServoGains:
    """PD gains of the joint servo that tracks the plan (computed torque: a_ref = theta'' + Kd (theta' - q') +
    Kp (theta - q); PD servo: q'' = Kp (theta - q) - Kd q').

    Attributes: ``kp_per_s2`` [1/s^2], ``kd_per_s`` [1/s] (they act on accelerations).
    """

    kp_per_s2: float
    kd_per_s: float

    def __post_init__(self) -> None:
        _check_positive_finite("ServoGains.kp_per_s2", self.kp_per_s2)
        _check_positive_finite("ServoGains.kd_per_s", self.kd_per_s)


SERVO_GAINS = ServoGains(kp_per_s2=3600.0, kd_per_s=120.0)
"""The gains the demo and ``tfs simulate`` run and ``tfs verify`` checks (critically damped, 60 rad/s, 0.14 rad per
420 Hz period). With Kp = 400 the demo's 80 N push deflects the elbow by 33 deg; with 3600, by 10 deg, and every
torque stays within the URDF's effort limits (peak 0.30 of the limit)."""

SCREENING_GAINS = ServoGains(kp_per_s2=400.0, kd_per_s=40.0)
"""PD gains of the fit's float stability screening (:func:`tfs.stability.weights_locally_stable`, which the
default fit runs; changing them changes the fitted models) and of the stored tier-1 SOS certificates (searched for
these gains; other gains need new certificates). The gains that run and that ``tfs verify`` decides per piece are
:data:`SERVO_GAINS`."""


CONTROL_RATE_HZ = 420.0
"""The control rate of the humanoid's computed-torque loop [Hz] (the paper's, §3.2): the plan is sampled and the
torque held once per period of 1 / 420 s. The robot loop, the command line, the demo and the proofs read it here."""


PAPER = TFSParams()
"""The paper's parameter set (N = 20, gamma = eps = 0.005, beta = 4, mu = 3, tau 15..2000)."""
