"""Monte-Carlo perturbation campaigns: random pushes on a humanoid performing a movement model, and what each
push did.

The pushes are drawn from documented distributions (:class:`PushDistribution`), run ``i`` of a campaign with seed
``S`` from its own generator ``numpy.random.default_rng([S, i])``: the same run whatever the campaign's size, its
order or the worker that runs it. Every run lasts the same :func:`campaign_duration_s` (the movement, the
longest push starting at the movement's end, the settling time), so one unperturbed run serves as the baseline
of all of them. Per run (:func:`push_metrics`): the recovery time (after the release, until every driven DOF
stays within 1 deg of the unperturbed run), the peak torque over its effort limit, the saturation, the final
error against the unperturbed run, and the push's impulse.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .control import ControlSettings, PlantDivergedError, Push, SimulationResult, simulate
from .experiment import RECOVERY_TOLERANCE_RAD, TFSPlanner
from .joint_map import JointMap
from .models import Robot

__all__ = ["PushDistribution", "DEFAULT_DISTRIBUTION", "CAMPAIGN_CONTROL", "draw_push", "campaign_duration_s",
           "simulate_run", "push_metrics", "push_to_dict", "push_from_dict", "run_push"]


@dataclass(frozen=True)
class PushDistribution:
    """Where the random pushes of a campaign come from (all independent).

    Parameters
    ----------
    magnitude_n : tuple of float
        The force's magnitude [N], uniform on ``[low, high]`` (the paper's push is 80 N).
    duration_s : tuple of float
        How long it acts [s], uniform on ``[low, high]`` (the paper's: 2.5 s).
    frames : tuple of str
        Frame suffixes; the frame is ``SIDE_SUFFIX`` of the side the model drives, drawn uniformly (hand,
        forearm, upper arm of human.urdf).
    onset_fraction : tuple of float
        The onset as a fraction of the movement's duration, uniform on ``[low, high]``.

    Notes
    -----
    The direction is uniform on the unit sphere (a standard normal 3-vector, normalised).
    """

    magnitude_n: tuple[float, float] = (20.0, 120.0)
    duration_s: tuple[float, float] = (0.1, 2.5)
    frames: tuple[str, ...] = ("hand", "lowerarm", "upperarm")
    onset_fraction: tuple[float, float] = (0.0, 1.0)

    def to_dict(self) -> dict:
        """The distribution as a JSON-ready dict.

        Returns
        -------
        dict
        """
        return {k: list(v) for k, v in asdict(self).items()}


DEFAULT_DISTRIBUTION = PushDistribution()
"""The campaign's distributions unless told otherwise."""

CAMPAIGN_CONTROL = ControlSettings(substeps=8)
"""The controller of every run: 420 Hz, :data:`tfs.params.SERVO_GAINS`, URDF effort limits and 8 plant substeps
per period, as ``tfs simulate`` runs by default (the setting for quantitative push responses:
``docs/measurements/robots.md``)."""


def draw_push(seed: int, index: int, *, side: str, movement_s: float,
              dist: PushDistribution = DEFAULT_DISTRIBUTION) -> Push:
    """Push ``index`` of the campaign with seed ``seed``, from its own generator ``default_rng([seed, index])``.

    Parameters
    ----------
    seed : int
        The campaign's seed (>= 0).
    index : int
        The run's index (>= 0).
    side : str
        ``'right'`` or ``'left'``: the arm the model drives.
    movement_s : float
        The movement's duration [s] (the onset is drawn inside it).
    dist : PushDistribution
        The distributions.

    Returns
    -------
    Push
    """
    rng = np.random.default_rng([int(seed), int(index)])
    magnitude = rng.uniform(*dist.magnitude_n)
    v = rng.standard_normal(3)
    direction = v / np.linalg.norm(v)
    onset = rng.uniform(*dist.onset_fraction) * float(movement_s)
    length = rng.uniform(*dist.duration_s)
    frame = f"{side}_{dist.frames[int(rng.integers(len(dist.frames)))]}"
    return Push(frame=frame, force_n=tuple(magnitude * direction), t_start_s=float(onset),
                t_end_s=float(onset + length))


def campaign_duration_s(movement_s: float, settle_s: float, dist: PushDistribution = DEFAULT_DISTRIBUTION) -> float:
    """Simulated time of every run: the latest possible release plus ``settle_s`` [s].

    Parameters
    ----------
    movement_s : float
        The movement's duration [s].
    settle_s : float
        Time simulated after the latest possible release [s].
    dist : PushDistribution
        The distributions.

    Returns
    -------
    float
    """
    return max(movement_s, dist.onset_fraction[1] * movement_s + dist.duration_s[1]) + settle_s


def simulate_run(model, robot: Robot, joint_map: JointMap, *, duration_s: float, control: ControlSettings,
                 pushes: tuple[Push, ...] = ()) -> SimulationResult:
    """One closed-loop run of the model from rest at its start posture (the TFS fed the realised angles).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The model.
    robot : Robot
        The robot.
    joint_map : JointMap
        Maps the model's DOFs.
    duration_s : float
        Simulated time [s].
    control : ControlSettings
        Rate, gains, integration.
    pushes : tuple of Push
        The pushes.

    Returns
    -------
    SimulationResult
    """
    jm = joint_map.select(model.joint_names)
    q0 = jm.to_q(np.asarray(model.start, dtype=float), robot.neutral())
    return simulate(robot, jm, TFSPlanner(model, rate_hz=control.rate_hz), duration_s=duration_s, control=control,
                    q0=q0, pushes=pushes)


def push_to_dict(push: Push) -> dict:
    """A push as JSON-ready numbers (exact: floats round-trip through JSON).

    Parameters
    ----------
    push : Push
        The push.

    Returns
    -------
    dict
    """
    return {"frame": push.frame, "force_n": [float(f) for f in push.force_n], "t_start_s": float(push.t_start_s),
            "t_end_s": float(push.t_end_s)}


def push_from_dict(d: dict) -> Push:
    """The push of :func:`push_to_dict`.

    Parameters
    ----------
    d : dict
        The dict.

    Returns
    -------
    Push
    """
    return Push(frame=d["frame"], force_n=tuple(d["force_n"]), t_start_s=d["t_start_s"], t_end_s=d["t_end_s"])


def push_metrics(free: SimulationResult, pushed: SimulationResult | None, push: Push, *,
                 tol_rad: float = RECOVERY_TOLERANCE_RAD) -> dict:
    """What a push did, against the unperturbed run of the same length.

    Parameters
    ----------
    free : SimulationResult
        The unperturbed run.
    pushed : SimulationResult or None
        The pushed run (None: the plant diverged).
    push : Push
        The push.
    tol_rad : float
        Recovery band [rad] (default 1 deg).

    Returns
    -------
    dict
        ``magnitude_n``, ``impulse_ns`` (magnitude x duration), ``recovered`` (back within the band before the
        end), ``recovery_s`` (None when not recovered), ``peak_torque_ratio`` (max over joints of peak |tau| /
        limit), ``saturated`` and ``saturated_s`` (summed over joints), ``final_error_deg`` (largest |theta_R -
        theta_R unperturbed| at the end), ``max_deviation_deg`` and ``diverged``.
    """
    magnitude = float(np.linalg.norm(push.force_n))
    out = {"magnitude_n": magnitude, "impulse_ns": magnitude * (push.t_end_s - push.t_start_s)}
    if pushed is None:
        return {**out, "diverged": True, "recovered": False, "recovery_s": None, "peak_torque_ratio": None,
                "saturated": None, "saturated_s": None, "final_error_deg": None, "max_deviation_deg": None}
    t = pushed.time_s
    dev = np.max(np.abs(pushed.q_real - free.q_real), axis=1)
    outside = np.flatnonzero((t >= push.t_end_s) & (dev > tol_rad))
    recovered = outside.size == 0 or outside[-1] < t.size - 1
    recovery = 0.0 if outside.size == 0 else float(t[outside[-1] + 1] - push.t_end_s) if recovered else None
    sat = pushed.saturation
    return {**out, "diverged": False, "recovered": bool(recovered), "recovery_s": recovery,
            "peak_torque_ratio": float(np.max(sat.peak_abs_tau_nm / sat.limit_nm)),
            "saturated": bool(sat.any_saturated), "saturated_s": float(np.sum(sat.saturated_time_s)),
            "final_error_deg": float(np.rad2deg(dev[-1])), "max_deviation_deg": float(np.rad2deg(dev.max()))}


def run_push(model, robot: Robot, joint_map: JointMap, free: SimulationResult, push: Push, *, duration_s: float,
             control: ControlSettings) -> dict:
    """Simulate one pushed run and measure it (:func:`push_metrics`); a diverging plant is an outcome.

    Parameters
    ----------
    model : tfs.model.MovementModel
        The model.
    robot : Robot
        The robot.
    joint_map : JointMap
        Maps the model's DOFs.
    free : SimulationResult
        The unperturbed run, ``duration_s`` long.
    push : Push
        The push.
    duration_s : float
        Simulated time [s] (:func:`campaign_duration_s`).
    control : ControlSettings
        As the unperturbed run.

    Returns
    -------
    dict
    """
    try:
        pushed = simulate_run(model, robot, joint_map, duration_s=duration_s, control=control, pushes=(push,))
    except PlantDivergedError:
        pushed = None
    return push_metrics(free, pushed, push)
