"""Figures 1-3 of the paper, computed from the running code and drawn with matplotlib (Agg backend).

Each ``figureN_data`` function returns the numbers (so tests check them), each ``plot_figureN`` draws them and
saves a PNG.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .params import PAPER, TFSParams
from .plotting import pyplot as _pyplot
from .plotting import save_figure
from .primitive import MovementPrimitive, Rollout

__all__ = [
    "Figure1", "figure1_data", "plot_figure1",
    "Figure2", "figure2_data", "plot_figure2",
    "Figure3", "figure3_data", "plot_figure3",
]

FIGURE_RATE_HZ = 1000.0
"""Figures are sampled at 1 kHz (the stepper error there is ~1e-5 rad, invisible in a plot)."""


@dataclass(frozen=True)
class Figure1:
    """The N primitives for G = 1 from rest at 0 (theta_R = theta): positions x (T, N), velocities v (T, N)."""

    time_s: np.ndarray
    x: np.ndarray
    v: np.ndarray
    tau: np.ndarray

    @property
    def peak_time_s(self) -> np.ndarray:
        """Time of each primitive's velocity peak [s], shape (N,)."""
        return self.time_s[np.argmax(self.v, axis=0)]


def figure1_data(params: TFSParams = PAPER, *, G: float = 1.0, duration_s: float = 3.0) -> Figure1:
    """Paper Figure 1: every primitive of one DOF driven to G from rest.

    Parameters
    ----------
    params : TFSParams
        The primitives' parameters (default the paper's).
    G : float
        The goal [rad].
    duration_s : float
        Simulated time [s], sampled at :data:`FIGURE_RATE_HZ`.

    Returns
    -------
    Figure1
        Positions and velocities of every primitive.
    """
    N = params.n_primitives
    mp = MovementPrimitive(start=[0.0], goal=[G], weights=np.full((1, N), 1.0 / N), params=params)
    ro = mp.rollout(duration_s=duration_s, rate_hz=FIGURE_RATE_HZ, record_state=True)
    return Figure1(time_s=ro.time_s, x=ro.x[:, 0, :], v=ro.v[:, 0, :], tau=params.tau)


def plot_figure1(fig1: Figure1, path: str | Path) -> Path:
    """Draw Figure 1 (primitive positions and velocities) as a PNG.

    Parameters
    ----------
    fig1 : Figure1
        What :func:`figure1_data` computed.
    path : str or Path
        The PNG to write (its folder must exist).

    Returns
    -------
    Path
        The PNG written.
    """
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    colors = plt.cm.viridis(np.linspace(0, 1, fig1.x.shape[1]))
    for i in range(fig1.x.shape[1]):
        ax1.plot(fig1.time_s, fig1.x[:, i], color=colors[i], lw=1)
        ax2.plot(fig1.time_s, fig1.v[:, i], color=colors[i], lw=1)
    ax1.set_ylabel("x_i [rad]")
    ax2.set_ylabel("v_i [rad/s]")
    ax2.set_xlabel("time [s]")
    ax1.set_title(f"Figure 1: the {fig1.x.shape[1]} primitives, G = 1 (tau {fig1.tau[0]:g} ... {fig1.tau[-1]:g} 1/s)")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


@dataclass(frozen=True)
class Figure2:
    """Fit of one recorded movement of one DOF: recorded and fitted position/velocity on the recording's grid."""

    time_s: np.ndarray
    theta_recorded: np.ndarray
    theta_dot_recorded: np.ndarray
    theta_fitted: np.ndarray
    theta_dot_fitted: np.ndarray
    primitive: MovementPrimitive
    label: str

    @property
    def relative_rmse(self) -> float:
        """Position RMSE divided by the recording's range of motion [-]."""
        rom = float(np.ptp(self.theta_recorded))
        return float(np.sqrt(np.mean((self.theta_fitted - self.theta_recorded) ** 2)) / rom) if rom > 0 else 0.0


def figure2_data(theta_rad, *, rate_hz: float, params: TFSParams = PAPER, label: str = "",
                 replay_substeps: int = 10) -> Figure2:
    """Paper Figure 2: fit one DOF's recorded movement and replay it on its grid.

    Parameters
    ----------
    theta_rad : array-like, shape (T,)
        The recorded angle [rad].
    rate_hz : float
        Its sample rate [Hz].
    params : TFSParams
        The primitives' parameters.
    label : str
        What was recorded, for the plot.
    replay_substeps : int
        Stepper substeps per sample of the replay.

    Returns
    -------
    Figure2
        Recorded and fitted angle and velocity, and the fitted primitive.
    """
    from .learning import savgol_velocity

    theta = np.asarray(theta_rad, dtype=float).reshape(-1)
    mp = MovementPrimitive.fit(theta, rate_hz=rate_hz, params=params)
    ro = mp.rollout(duration_s=(theta.size - 1) / rate_hz, rate_hz=rate_hz, substeps=replay_substeps)
    return Figure2(
        time_s=ro.time_s, theta_recorded=theta, theta_dot_recorded=savgol_velocity(theta, rate_hz),
        theta_fitted=ro.theta[:, 0], theta_dot_fitted=ro.theta_dot[:, 0], primitive=mp, label=label,
    )


def plot_figure2(fig2: Figure2, path: str | Path) -> Path:
    """Draw Figure 2 (recorded and fitted angle and velocity) as a PNG.

    Parameters
    ----------
    fig2 : Figure2
        What :func:`figure2_data` computed.
    path : str or Path
        The PNG to write (its folder must exist).

    Returns
    -------
    Path
        The PNG written.
    """
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax1.plot(fig2.time_s, np.rad2deg(fig2.theta_recorded), "k", lw=2, label="recorded")
    ax1.plot(fig2.time_s, np.rad2deg(fig2.theta_fitted), "r--", lw=1.5, label="TFS fit")
    ax2.plot(fig2.time_s, np.rad2deg(fig2.theta_dot_recorded), "k", lw=2, label="recorded (Savitzky-Golay)")
    ax2.plot(fig2.time_s, np.rad2deg(fig2.theta_dot_fitted), "r--", lw=1.5, label="TFS fit")
    ax1.set_ylabel("angle [deg]")
    ax2.set_ylabel("velocity [deg/s]")
    ax2.set_xlabel("time [s]")
    ax1.legend(loc="best")
    ax1.set_title(f"Figure 2: fit of {fig2.label or 'a recorded movement'} "
                  f"(RMSE {100 * fig2.relative_rmse:.2f} % of range)")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


@dataclass(frozen=True)
class Figure3:
    """A plan perturbed by theta_R forced to ``theta_R_forced_rad`` over [t0, t1], beside the unperturbed plan."""

    perturbed: Rollout
    unperturbed: Rollout
    window_s: tuple[float, float]
    theta_R_forced_rad: float
    goal_rad: float


def figure3_data(params: TFSParams = PAPER, *, G: float = 1.0, window_s: tuple[float, float] = (0.5, 0.7),
                 theta_R_forced_rad: float = 0.0, duration_s: float = 3.0) -> Figure3:
    """Paper Figure 3: theta_R forced to 0 from t = 0.5 to 0.7 s; the plan slows, then returns and reaches G.

    Parameters
    ----------
    params : TFSParams
        The primitives' parameters.
    G : float
        The goal [rad].
    window_s : tuple of 2 floats
        When theta_R is forced [s].
    theta_R_forced_rad : float
        The forced angle [rad].
    duration_s : float
        Simulated time [s].

    Returns
    -------
    Figure3
        The perturbed and the unperturbed plan.
    """
    N = params.n_primitives
    mp = MovementPrimitive(start=[0.0], goal=[G], weights=np.full((1, N), 1.0 / N), params=params)
    t0, t1 = window_s

    def theta_R(t_s: float, _state):
        return np.array([theta_R_forced_rad]) if t0 <= t_s < t1 else None

    pert = mp.rollout(duration_s=duration_s, rate_hz=FIGURE_RATE_HZ, theta_R=theta_R)
    free = mp.rollout(duration_s=duration_s, rate_hz=FIGURE_RATE_HZ)
    return Figure3(perturbed=pert, unperturbed=free, window_s=(t0, t1), theta_R_forced_rad=theta_R_forced_rad,
                   goal_rad=G)


def plot_figure3(fig3: Figure3, path: str | Path) -> Path:
    """Draw Figure 3 (the perturbed and the unperturbed plan) as a PNG.

    Parameters
    ----------
    fig3 : Figure3
        What :func:`figure3_data` computed.
    path : str or Path
        The PNG to write (its folder must exist).

    Returns
    -------
    Path
        The PNG written.
    """
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    for ax in (ax1, ax2):
        ax.axvspan(*fig3.window_s, color="orange", alpha=0.25, label="theta_R forced")
    ax1.plot(fig3.unperturbed.time_s, fig3.unperturbed.theta[:, 0], "k", lw=1.5, label="unperturbed")
    ax1.plot(fig3.perturbed.time_s, fig3.perturbed.theta[:, 0], "r", lw=1.5, label="perturbed")
    ax2.plot(fig3.unperturbed.time_s, fig3.unperturbed.theta_dot[:, 0], "k", lw=1.5)
    ax2.plot(fig3.perturbed.time_s, fig3.perturbed.theta_dot[:, 0], "r", lw=1.5)
    ax1.set_ylabel("theta [rad]")
    ax2.set_ylabel("theta' [rad/s]")
    ax2.set_xlabel("time [s]")
    ax1.legend(loc="lower right")
    ax1.set_title(f"Figure 3: theta_R forced to {fig3.theta_R_forced_rad:g} rad "
                  f"from {fig3.window_s[0]:g} to {fig3.window_s[1]:g} s")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
