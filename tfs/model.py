"""Multi-joint movement models: a recording as a sequence of segments of TFS mixtures (paper §2.2, §3.4, §4).

A :class:`MovementModel` is an immutable value: the sequence of :class:`Segment` s cut at the zero-velocity points
of the whole movement (:mod:`tfs.segmentation`), each with its start posture and its goal posture (the subgoal),
start time and duration; inside a segment every DOF is a short sequence of :class:`Piece` s (its own sub-goals at
its turning points and rests), each a mixture of N primitives with its goal, its N weights and the parameters
it was fitted with. A DOF that is monotonic over a segment has one piece: then the segment is exactly the
paper's (start, goal G, weights). Replay is :mod:`tfs.replay`.

Fitting (:func:`fit_model`), per DOF, piece after piece, with the *replay's* initial condition:

- **continuity** (DESIGN §3): a piece starts with every primitive at x_i = 0 and every v_i equal to the plan's
  theta' at the switch, from the plan's theta (not the recorded one). Since sum w = 1, theta and theta' are
  continuous at every switch. The fit simulates the regressors with exactly that initial condition
  (:func:`tfs.learning.primitive_regressors` with ``v0``), so fit and replay run the same numbers, and the
  sequential fit corrects the drift of the previous pieces. The first piece starts from the recorded velocity.
- **scale-invariant gain** for small |G| (DESIGN §1): eps = max(eps_rel * G^2, eps_floor_rad2). With eps
  proportional to G^2 the gain gamma + x^2/(G^2 + eps) is a function of x/G only, so the basis has the same shape
  for G = 1 rad and G = 1 mrad; eps_rel = 0.005 is the paper's eps/G^2 at G = 1; the floor makes G = 0 well
  defined (x stays at 0 from rest; no NaN, no division by zero).
- **time-scaled bank**: a piece longer than ``max_bank_s`` runs with ``TFSParams.time_scaled(max_bank_s / T)``
  (tau, beta, mu scaled together); the slowest paper primitive has settled after ~2-3 s.
- **target**: the paper fits the velocity; the benchmark measures the position, and velocity errors integrate
  into position drift. The fit minimises ``||X w - (theta - theta_0)||^2 + a^2 ||V w - theta'||^2`` with
  a = ``velocity_weight_s`` under sum w = 1 (:func:`tfs.learning.fit_constrained`).
- **adaptive refinement**: a piece whose RMSE exceeds ``refine_tolerance_rel`` x the DOF's range of motion is
  split at its slowest interior sample and both halves refitted (pieces no shorter than ``min_split_s``); the
  split is kept only if the two halves fit the range better than the one piece (the second half starts from the
  first's exit state, and a poor one can make a split worse: without this check, fits of 30-50 short pieces
  with 17 % error were measured).
- **jumps** (``jump_speed_rad_s``): a step between two samples that no human joint makes (UI-PRMD m08_s01 has
  25 deg steps of the humeral rotation in one frame) gets a piece of its own over that one interval, with the
  bank time-scaled to it, so the plan crosses it between the two samples as the recording does; the velocity is
  estimated on each side separately (:func:`stretch_velocity`), and fitting warns with the rows.

- **the ODE, not a discretisation**: the regressors are the stepper's converged solution
  (:mod:`tfs.stepper`: error-controlled steps), and the replay samples the same solution at any rate with pieces
  taking over at their exact instants (:mod:`tfs.driver`), so the fit's accuracy holds at the robot's 420 Hz
  and against cvodes (bench/README.md has the figures and the measurements that chose the settings).
- **conditioning** (:func:`chain_gain`): a chain of short pieces can amplify a perturbation of its start state
  (and so every step's error, and the robot's tracking error); the gain is measured on the chain's replay from a
  perturbed angle and velocity, and while it exceeds ``perturbation_gain_max`` the DOF is refitted: first with
  rows that pull every piece's exit-velocity sensitivities towards 0 (``sensitivity_weight``, then 3x), then with
  the weights bounded tighter (sum |w| <= :data:`BOUNDED_WEIGHT_L1`; kept if it fits within twice the error of
  the tries before it), then with twice the shortest split, and so on; when none meets the bound, the best
  conditioned of the accurate tries is kept. (Without the bounded tries, 7 of every 20th Kinect file replayed
  at 420 Hz up to 0.58 deg from cvodes; with them 0.006 deg at most.) Near-rest
  pieces of a DOF that moves far elsewhere amplify most (eps = 0.005 S^2 with a tiny S makes the gain explode
  under a perturbation of the DOF's size): S is floored at ``scale_floor_rom_rel`` of the DOF's range.
- **noise** (:mod:`tfs.noise`): a DOF whose estimated noise level exceeds ``noise_floor_rad`` is fitted smoothed
  and its pieces are not split below the noise left in it.
- **the fit check** (:func:`fit_problems`): a model whose plan misses its recording by more than
  ``max_error_rel`` of a DOF's range (or 3x its noise) or leaves the recorded range raises :class:`FitError`
  naming the DOF, the segment and the error (``force=True`` keeps it with a warning).

Model files (:func:`save_model`, :func:`load_model`): JSON, ``{"format": "tfs-movement-model", "version": 1}``,
the parameters, the fit settings, the segments and the provenance (source path, its sha256, software version).
Never pickled; every field is validated on load.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import __version__
from .driver import ChainPiece, run_chain
from .files import atomic_write, load_json
from .stepper import DEFAULT_TOLERANCE_RAD, StepperError
from .learning import DEFAULT_RELATIVE_RIDGE, fit_constrained, primitive_regressors, savgol_velocity
from .params import PAPER, ParameterError, TFSParams, settings_kwargs
from .noise import SMOOTH_POLYORDER, noise_sigma_rad, smooth_to_noise
from .recording import SPIKE_SPEED_RAD_S, RecordingWarning, format_ranges, implausible_angle
from .segmentation import DEFAULT_SEGMENTATION, SegmentationSettings, segment

__all__ = [
    "ModelError",
    "FitError",
    "FitWarning",
    "fit_problems",
    "chain_gain",
    "parameter_count",
    "FitSettings",
    "DEFAULT_FIT",
    "Piece",
    "Segment",
    "MovementModel",
    "fit_model",
    "save_model",
    "load_model",
    "model_to_dict",
    "model_from_dict",
    "piece_params",
    "find_jumps",
    "stretch_velocity",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "SUM_W_TOL",
]

MODEL_FORMAT = "tfs-movement-model"
MODEL_VERSION = 2

SUM_W_TOL = 1e-6
"""|sum w - 1| allowed in a model: the constrained fit gives 1e-15; more means an edited or corrupt file."""

TIME_TOL_S = 1e-9
"""Pieces and segments must tile time to this accuracy [s] (times are sample counts / rate, float round-off)."""


class ModelError(ValueError):
    """A movement model (in memory or in a file) that is not valid; the message says where and what."""


class FitError(ModelError):
    """A fitted model that misses its recording by more than the documented bound (:func:`fit_problems`)."""


class FitWarning(UserWarning):
    """A fit that fails the check was kept on request (``force=True``)."""


def _real(where: str, value, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ModelError(f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ModelError(f"{where} must be finite, got {v!r}")
    if positive and v <= 0:
        raise ModelError(f"{where} must be > 0, got {v!r}")
    if nonneg and v < 0:
        raise ModelError(f"{where} must be >= 0, got {v!r}")
    return v


def _array(where: str, value, shape: tuple) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{where} must be numeric, got {type(value).__name__}") from None
    if a.shape != shape:
        raise ModelError(f"{where} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{where} contains NaN or inf")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, kw_only=True)
class FitSettings:
    """Hyper-parameters of :func:`fit_model` (module docstring: the measurements that chose them).

    Attributes
    ----------
    segmentation : SegmentationSettings
    eps_rel : float — eps = max(eps_rel * G^2, eps_floor_rad2) per piece [-] (paper's eps/G^2 at G = 1).
    eps_floor_rad2 : float — floor of eps [rad^2] (the shape of a 1 mrad move; G = 0 stays well defined).
    scale_floor_rom_rel : float — the scale S of eps = eps_rel * S^2 is at least this fraction of the DOF's range
        of motion: a near-rest piece of a DOF that moves far elsewhere keeps a gain that a perturbation of the
        DOF's own size cannot blow up (module docstring, bench/README.md).
    max_bank_s : float — pieces longer than this run a bank time-scaled by max_bank_s / duration [s].
    velocity_weight_s : float — a in the target ||X w - dtheta||^2 + a^2 ||V w - theta'||^2 [s].
    ridge_rel : float — Tikhonov weight relative to the mean squared regressor.
    refine_tolerance_rel : float — a piece is split while its RMSE > this x the DOF's range of motion [-]
        (0.1 %: bench/README.md has how it was chosen).
    refine_tolerance_abs_rad : float — ... and > this [rad] (no refinement below sensor resolution).
    min_split_s : float — refinement never makes a piece shorter than this [s].
    use_start_velocity : bool — the first piece starts with the recorded velocity (else from rest).
    perturbation_gain_max : float — a DOF is refitted (sensitivity rows, bounded weights, then longer pieces)
        while its chain of
        pieces amplifies a perturbation of its start state by more than this factor (:func:`chain_gain`); 100
        keeps the stepper's 1e-7 rad local error below 0.01 deg at every rate (bench/README.md).
    max_weight_l1 : float — bound on sum |w_i| of every piece, enforced by raising the piece's ridge tenfold
        until it holds. Given the robot's tracking error e, the primitives decouple and a perturbation moves theta
        by sum_i w_i dx_i, so sum |w| bounds how much the plan amplifies the primitives' response. Measured on
        the bundled drinking model under the demo's 80 N push (Kp = 3600): unbounded, near-rest pieces reach
        |w| = 58 and the elbow's plan bends by 119 deg (peak torque 14x the URDF limit); 64 gives 13 deg and
        0.80 of the limits; 16 gives 5 deg but costs fit accuracy on the benchmark (worst DOF 30 % of ROM
        against 4.8 % unbounded: the refinement then splits into many tiny pieces).
    stable_weights : bool — raise a piece's ridge tenfold while its weights make the mu-coupled mixture unstable
        with the robot blocked at the piece's start or PD-servoed (a float eigenvalue check,
        :func:`proofs.tier2.weights_locally_stable`; DESIGN §4: signed weights can be unstable). It does not look
        at other hold angles: ``tfs verify MODEL`` decides every piece exactly over its whole hold interval and
        refutes those a hold breaks, with the hold.
    proved_pieces : bool — instead, raise a piece's ridge until its weights are proved stable, exactly, with the
        robot blocked at every hold angle, PD-servoed and under computed torque with the gains the simulation runs
        (:func:`proofs.pieces.fit_piece_proved`, the check ``tfs verify`` makes); a piece still unproved at the
        largest ridge raises :class:`FitError`. Off by default: measured on every 40th recording of the benchmark
        set it costs fit accuracy (median 0.029 -> 0.34 %, worst 0.14 -> 2.7 % of ROM) and 35x the fit time
        (bench/README.md).
    end_weight : float — weight of the exit-state rows (end position, end velocity), relative to all other rows.
    end_velocity_weight_s : float — the end-velocity row's scale [s].
    sensitivity_weight : float — when a DOF's chain fails the conditioning check, it is refitted with rows that
        pull each piece's exit-velocity sensitivities (to its start velocity and start angle) towards 0, with this
        weight and then 3x it, before the pieces are lengthened (module docstring); 0: lengthen only.
    jump_speed_rad_s : float — a sample interval over which some DOF moves faster than this [rad/s] is a jump
        (a tracking artefact): it gets a piece of its own, with the bank time-scaled to that one interval, and
        velocities are estimated on each side separately. 15 rad/s (860 deg/s) lies between the fastest real
        joint speed of the benchmark set (349 deg/s) and its jumps (25 deg in one 10 ms frame, 2420-2550 deg/s,
        UI-PRMD m08_s01); :data:`tfs.recording.SPIKE_SPEED_RAD_S` is the (higher) speed at which loading warns.
    noise_floor_rad : float — a DOF whose estimated noise level is above this [rad] is fitted smoothed (0.05 deg:
        above the quantisation of the benchmark's Vicon and UE-ADL angles, below any added sensor noise).
    max_error_rel : float — the fit check's bound on a DOF's RMSE, relative to its range of motion [-] (or 3x its
        noise level, whichever is larger).
    range_margin_rel : float — how far, relative to its range of motion, a DOF's plan may leave the recorded
        range before the fit check refuses it [-].
    """

    segmentation: SegmentationSettings = field(default=DEFAULT_SEGMENTATION)
    eps_rel: float = 0.005
    eps_floor_rad2: float = 5e-9
    scale_floor_rom_rel: float = 0.05
    max_bank_s: float = 2.0
    velocity_weight_s: float = 0.02
    ridge_rel: float = DEFAULT_RELATIVE_RIDGE
    refine_tolerance_rel: float = 0.001
    refine_tolerance_abs_rad: float = 1e-5
    min_split_s: float = 0.03
    perturbation_gain_max: float = 100.0
    use_start_velocity: bool = True
    max_weight_l1: float = 64.0
    stable_weights: bool = True
    proved_pieces: bool = False
    end_weight: float = 0.0
    end_velocity_weight_s: float = 0.1
    sensitivity_weight: float = 0.03
    jump_speed_rad_s: float = 15.0
    noise_floor_rad: float = math.radians(0.05)
    max_error_rel: float = 0.05
    range_margin_rel: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.segmentation, SegmentationSettings):
            raise ModelError(f"FitSettings.segmentation must be a SegmentationSettings, got "
                             f"{type(self.segmentation).__name__}")
        for name in ("eps_rel", "eps_floor_rad2", "max_bank_s", "min_split_s",
                     "perturbation_gain_max", "max_weight_l1", "jump_speed_rad_s", "noise_floor_rad",
                     "max_error_rel", "range_margin_rel"):
            _real(f"FitSettings.{name}", getattr(self, name), positive=True)
        for name in ("velocity_weight_s", "ridge_rel", "end_weight", "sensitivity_weight", "end_velocity_weight_s", "refine_tolerance_rel", "refine_tolerance_abs_rad",
                     "scale_floor_rom_rel"):
            _real(f"FitSettings.{name}", getattr(self, name), nonneg=True)
        for name in ("stable_weights", "proved_pieces"):
            if not isinstance(getattr(self, name), bool):
                raise ModelError(f"FitSettings.{name} must be a bool, got {getattr(self, name)!r}")
        if not isinstance(self.use_start_velocity, bool):
            raise ModelError(f"FitSettings.use_start_velocity must be a bool, got {self.use_start_velocity!r}")

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["segmentation"] = self.segmentation.to_dict()
        return {k: (v if isinstance(v, (bool, dict)) else float(v)) for k, v in d.items()}

    @classmethod
    def from_dict(cls, data: dict) -> "FitSettings":
        d = settings_kwargs(cls, data, what="fit setting", error=ModelError)
        if "segmentation" in d:
            d["segmentation"] = SegmentationSettings.from_dict(d["segmentation"])
        return cls(**d)


DEFAULT_FIT = FitSettings()

MAX_RIDGE_REL = 1e6
"""Largest relative ridge a piece's fit escalates to (weights then within ~1e-6 of the uniform mixture)."""

SAFEGUARD_RIDGE_STEP = 2.0
"""Factor by which the stability safeguard raises a piece's ridge per try: the first proved weights are within this
factor of the smallest proved ridge (a coarser step costs accuracy: bench/README.md)."""


def piece_params(base: TFSParams, G: float, duration_s: float, settings: FitSettings = DEFAULT_FIT, *,
                 excursion: float = 0.0, jump: bool = False, rom_rad: float = 0.0) -> TFSParams:
    """Parameters of one piece: the base bank, time-scaled if longer than ``max_bank_s``, eps scaled with S^2.

    Parameters
    ----------
    base : TFSParams — the model's base parameters (paper's by default).
    G : float — goal displacement of the piece [rad]; duration_s : float — its duration [s].
    excursion : float — largest |theta - theta_start| over the piece [rad].

    eps = max(eps_rel * S^2, eps_floor_rad2) with S = max(|G|, excursion): scaling with G^2 alone makes the gain
    x^2 / (G^2 + eps) enormous when a piece with G ~ 0 starts with a velocity that carries it away from 0 (the
    fit then needs weights of +-1000 and the model amplifies a 1e-6 rad perturbation to tens of rad, measured
    on ADL005DL3); with S the gain stays O(1) over the piece's actual motion.
    """
    p = base
    if duration_s > settings.max_bank_s or jump:
        p = p.time_scaled(settings.max_bank_s / duration_s)
    S = max(abs(float(G)), float(excursion), settings.scale_floor_rom_rel * float(rom_rad))
    return replace(p, eps=max(settings.eps_rel * S * S, settings.eps_floor_rad2))


@dataclass(frozen=True, kw_only=True)
class Piece:
    """One DOF's mixture towards one sub-goal (eqs. 1-4).

    At the switch into the piece (time ``t_start_s``) the primitives restart at x_i = 0 with v_i = theta'
    (continuity), and run towards ``G = goal - theta(t_start)``.

    Attributes
    ----------
    t_start_s : float — start time from the model's origin [s]; duration_s : float — > 0 [s].
    goal : float — the sub-goal, an absolute joint angle [rad].
    weights : ndarray, shape (N,) — w_i, sum 1.
    params : TFSParams — the parameters the piece was fitted with and is replayed with.
    """

    t_start_s: float
    duration_s: float
    goal: float
    weights: np.ndarray
    params: TFSParams

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_start_s", _real("Piece.t_start_s", self.t_start_s))
        d = _real("Piece.duration_s", self.duration_s)
        if d <= 0:
            raise ModelError(f"a piece must end after it starts: duration_s = {d!r} at t = {self.t_start_s} s")
        object.__setattr__(self, "duration_s", d)
        object.__setattr__(self, "goal", _real("Piece.goal", self.goal))
        if not isinstance(self.params, TFSParams):
            raise ModelError(f"Piece.params must be TFSParams, got {type(self.params).__name__}")
        n = self.params.n_primitives
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (n,):
            raise ModelError(f"piece at t = {self.t_start_s:.6g} s: weights must have length n_primitives = {n}, "
                             f"got shape {w.shape}")
        w = _array("Piece.weights", w, (n,))
        if abs(float(w.sum()) - 1.0) > SUM_W_TOL:
            raise ModelError(f"piece at t = {self.t_start_s:.6g} s: sum of weights is {w.sum():.9g}, must be 1 "
                             f"within {SUM_W_TOL:g} (the attractor is at G only for sum w = 1)")
        object.__setattr__(self, "weights", w)

    @property
    def t_end_s(self) -> float:
        return self.t_start_s + self.duration_s


@dataclass(frozen=True, kw_only=True)
class Segment:
    """One segment between zero-velocity points of the whole movement.

    Attributes
    ----------
    t_start_s : float — [s]; duration_s : float — > 0 [s].
    start : ndarray, shape (D,) — posture at the segment's start [rad] (recorded; replay starts from the plan).
    goal : ndarray, shape (D,) — the segment's subgoal posture [rad] (= the last piece's goal of each DOF).
    pieces : tuple of D tuples of Piece — per DOF, pieces tiling [t_start_s, t_start_s + duration_s].
    """

    t_start_s: float
    duration_s: float
    start: np.ndarray
    goal: np.ndarray
    pieces: tuple

    def __post_init__(self) -> None:
        t0 = _real("Segment.t_start_s", self.t_start_s)
        dur = _real("Segment.duration_s", self.duration_s)
        if dur <= 0:
            raise ModelError(f"a segment must end after it starts: duration_s = {dur!r} at t = {t0} s")
        object.__setattr__(self, "t_start_s", t0)
        object.__setattr__(self, "duration_s", dur)
        pieces = tuple(tuple(p) for p in self.pieces)
        D = len(pieces)
        if D < 1:
            raise ModelError("a segment needs pieces for at least one DOF")
        object.__setattr__(self, "start", _array("Segment.start", self.start, (D,)))
        goal = _array("Segment.goal", self.goal, (D,))
        object.__setattr__(self, "goal", goal)
        for d, dof in enumerate(pieces):
            if not dof:
                raise ModelError(f"segment at t = {t0:.6g} s: DOF {d} has no pieces")
            t = t0
            for j, p in enumerate(dof):
                if not isinstance(p, Piece):
                    raise ModelError(f"segment at t = {t0:.6g} s, DOF {d}: piece {j} is not a Piece")
                if abs(p.t_start_s - t) > TIME_TOL_S:
                    raise ModelError(f"segment at t = {t0:.6g} s, DOF {d}: piece {j} starts at {p.t_start_s:.9g} s "
                                     f"but the previous one ends at {t:.9g} s; pieces must tile the segment")
                t = p.t_end_s
            if abs(t - (t0 + dur)) > TIME_TOL_S:
                raise ModelError(f"segment at t = {t0:.6g} s, DOF {d}: pieces end at {t:.9g} s, the segment at "
                                 f"{t0 + dur:.9g} s")
            if dof[-1].goal != goal[d]:
                raise ModelError(f"segment at t = {t0:.6g} s, DOF {d}: goal {goal[d]!r} differs from the last "
                                 f"piece's goal {dof[-1].goal!r}")
        object.__setattr__(self, "pieces", pieces)

    @property
    def t_end_s(self) -> float:
        return self.t_start_s + self.duration_s

    @property
    def n_dofs(self) -> int:
        return len(self.pieces)


def _remap_dof(pieces: tuple, a: float, b: float, new_a: float, new_b: float, base_a: float,
               settings: FitSettings) -> tuple:
    """Sub-goals of one DOF in a segment moved so that the segment runs from new_a to new_b instead of a to b.

    ``g_j' = g_j + (new_a - a) (1 - l_j) + (new_b - b) l_j``. When the segment's net displacement |b - a| is at
    least half of the DOF's excursion inside the segment, l_j = (g_j - a) / (b - a): the affine map of the
    sub-goals, under which every piece keeps its shape exactly up to scale (eps ~ G^2 makes the mixture scale
    invariant). Otherwise (a DOF that moves out and back, b ~ a) the affine map would blow the excursion up by
    (new_b - new_a) / (b - a); l_j is then the time fraction of the segment at the end of piece j, which is
    always well conditioned. A goal equal to the start is well defined either way. eps of every piece is
    scaled with the square of its displacement's change (the scale invariance), floored.
    """
    goals = np.array([p.goal for p in pieces])
    span = b - a
    excursion = float(np.ptp(np.concatenate([[a], goals])))
    if abs(span) > 0 and abs(span) >= 0.5 * excursion:
        lam = (goals - a) / span
    else:
        t0 = pieces[0].t_start_s
        total = pieces[-1].t_end_s - t0
        lam = np.array([(p.t_end_s - t0) / total for p in pieces])
    goals = goals + (new_a - a) * (1.0 - lam) + (new_b - b) * lam
    goals[-1] = new_b
    out, prev_old, prev = [], a, base_a
    for p, g in zip(pieces, goals):
        G_old, G = p.goal - prev_old, float(g) - prev
        eps = p.params.eps * (G / G_old) ** 2 if G_old != 0 else max(p.params.eps, settings.eps_rel * G * G)
        out.append(replace(p, goal=float(g), params=replace(p.params, eps=max(eps, settings.eps_floor_rad2))))
        prev_old, prev = p.goal, float(g)
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class MovementModel:
    """A fitted multi-joint movement: the sequence of segments (module docstring).

    Attributes
    ----------
    joint_names : tuple of str, length D.
    rate_hz : float — sampling rate of the recording it was fitted on [Hz] (replay at this rate is exact).
    start : ndarray, shape (D,) — start posture [rad]; start_velocity : ndarray, shape (D,) — [rad/s].
    segments : tuple of Segment — contiguous in time, the first starting at t = 0.
    params : TFSParams — the base parameters (each piece stores the ones it uses).
    fit : FitSettings — the settings it was fitted with.
    provenance : dict — source path, its sha256, software version (JSON-serialisable values).
    """

    joint_names: tuple
    rate_hz: float
    start: np.ndarray
    start_velocity: np.ndarray
    segments: tuple
    params: TFSParams = field(default=PAPER)
    fit: FitSettings = field(default=DEFAULT_FIT)
    provenance: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = self.joint_names
        if isinstance(names, str) or not all(isinstance(n, str) and n for n in names):
            raise ModelError(f"joint_names must be a sequence of non-empty strings, got {names!r}")
        names = tuple(names)
        if len(set(names)) != len(names):
            raise ModelError(f"joint_names must be unique, got {names!r}")
        D = len(names)
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "rate_hz", _real("MovementModel.rate_hz", self.rate_hz, positive=True))
        object.__setattr__(self, "start", _array("MovementModel.start", self.start, (D,)))
        object.__setattr__(self, "start_velocity", _array("MovementModel.start_velocity", self.start_velocity, (D,)))
        for d, name in enumerate(names):  # the recordings' rule: a plausible start and range of motion
            problem = implausible_angle(self.start[d])
            if problem:
                raise ModelError(f"the start of DOF {name} {problem}")
        segs = tuple(self.segments)
        if not segs:
            raise ModelError("a movement model needs at least one segment")
        t = 0.0
        for k, s in enumerate(segs):
            if not isinstance(s, Segment):
                raise ModelError(f"segment {k} is not a Segment")
            if s.n_dofs != D:
                raise ModelError(f"segment {k} has {s.n_dofs} DOFs, the model {D} ({names})")
            if abs(s.t_start_s - t) > TIME_TOL_S:
                raise ModelError(f"segment {k} starts at {s.t_start_s:.9g} s but the previous one ends at {t:.9g} s")
            for d, (name, dof) in enumerate(zip(names, s.pieces)):
                for what, goal in [("the goal", s.goal[d])] + [(f"piece {j}'s goal", p.goal) for j, p in enumerate(dof)]:
                    problem = implausible_angle(goal - self.start[d], span=True)
                    if problem:
                        raise ModelError(f"segment {k}, DOF {name}: {what} {problem} from the start")
                for p in dof:
                    if p.params.n_primitives != self.params.n_primitives:
                        raise ModelError(f"segment {k}: a piece has {p.params.n_primitives} primitives, the model "
                                         f"{self.params.n_primitives}")
            t = s.t_end_s
        object.__setattr__(self, "segments", segs)
        if not isinstance(self.params, TFSParams) or not isinstance(self.fit, FitSettings):
            raise ModelError("params must be TFSParams and fit FitSettings")
        if not isinstance(self.provenance, dict):
            raise ModelError(f"provenance must be a dict, got {type(self.provenance).__name__}")

    # -- views ----------------------------------------------------------------------------------------------------
    @property
    def n_dofs(self) -> int:
        return len(self.joint_names)

    @property
    def duration_s(self) -> float:
        return self.segments[-1].t_end_s

    @property
    def goal(self) -> np.ndarray:
        """Final posture [rad], shape (D,)."""
        return self.segments[-1].goal

    @property
    def subgoals(self) -> np.ndarray:
        """Segment goal postures [rad], shape (K, D)."""
        return np.array([s.goal for s in self.segments])

    @property
    def switch_times_s(self) -> np.ndarray:
        """Segment boundaries [s], shape (K + 1,)."""
        return np.array([0.0] + [s.t_end_s for s in self.segments])

    def dof_index(self, name_or_index) -> int:
        """Index of a DOF given by name or index."""
        if isinstance(name_or_index, (int, np.integer)) and not isinstance(name_or_index, bool):
            i = int(name_or_index)
            if not 0 <= i < self.n_dofs:
                raise ModelError(f"DOF index {i} out of range for {self.n_dofs} DOFs")
            return i
        if name_or_index not in self.joint_names:
            raise ModelError(f"no DOF named {name_or_index!r}; the model has {', '.join(self.joint_names)}")
        return self.joint_names.index(name_or_index)

    # -- modification (paper §4, items 3-4) ---------------------------------------------------------------------
    def with_goals(self, goals: dict, *, segment: int = -1) -> "MovementModel":
        """A model whose subgoal ``segment`` (default the final posture) is moved for some DOFs.

        Parameters
        ----------
        goals : dict — DOF name (or index) -> new goal angle [rad], absolute.
        segment : int — which segment's goal (Python indexing; -1: the final posture).

        The sub-goals of the segment (and of the next one, whose start moves) are remapped affinely, so every
        piece keeps its normalised shape; a goal equal to the start is well defined (all pieces then have
        G = 0 up to the pieces' own out-and-back moves).
        """
        K = len(self.segments)
        k = segment + K if segment < 0 else segment
        if not 0 <= k < K:
            raise ModelError(f"segment {segment} out of range for {K} segments")
        segs = list(self.segments)
        for key, value in goals.items():
            d = self.dof_index(key)
            new = _real(f"goal of {self.joint_names[d]}", value)
            problem = implausible_angle(new)
            if problem:
                raise ModelError(f"goal of {self.joint_names[d]}: {problem}")
            s = segs[k]
            base_a = self.start[d] if k == 0 else segs[k - 1].goal[d]
            dof = _remap_dof(s.pieces[d], float(s.start[d]), float(s.goal[d]), float(s.start[d]), new, base_a,
                             self.fit)
            segs[k] = _replace_dof(s, d, dof, goal=new)
            if k + 1 < K:
                n = segs[k + 1]
                dof = _remap_dof(n.pieces[d], float(n.start[d]), float(n.goal[d]), new, float(n.goal[d]), new,
                                 self.fit)
                segs[k + 1] = _replace_dof(n, d, dof, start=new)
        return replace(self, segments=tuple(segs))

    def with_start(self, start) -> "MovementModel":
        """A model that starts from another posture ``start`` (D,) [rad], converging to the same subgoals.

        The first segment's sub-goals are remapped affinely (its goal fixed), so its pieces keep their shape.
        """
        new = np.asarray(start, dtype=float).reshape(-1)
        if new.shape != (self.n_dofs,) or not np.all(np.isfinite(new)):
            raise ModelError(f"start must be {self.n_dofs} finite angles [rad], got {start!r}")
        s = self.segments[0]
        for d in range(self.n_dofs):
            dof = _remap_dof(s.pieces[d], float(s.start[d]), float(s.goal[d]), float(new[d]), float(s.goal[d]),
                             float(new[d]), self.fit)
            s = _replace_dof(s, d, dof, start=float(new[d]))
        return replace(self, start=new, segments=(s, *self.segments[1:]))

    def with_time_scale(self, factor: float) -> "MovementModel":
        """The same movement ``factor`` times slower (factor > 1) or faster (< 1).

        Every duration is multiplied by ``factor`` and every piece's parameters are
        ``time_scaled(1 / factor)`` (tau, beta, mu together): the plan is the original one at t / factor.
        """
        f = _real("time scale factor", factor, positive=True)

        def piece(p: Piece) -> Piece:
            return replace(p, t_start_s=p.t_start_s * f, duration_s=p.duration_s * f,
                           params=p.params.time_scaled(1.0 / f))

        segs = tuple(replace(s, t_start_s=s.t_start_s * f, duration_s=s.duration_s * f,
                             pieces=tuple(tuple(piece(p) for p in dof) for dof in s.pieces)) for s in self.segments)
        return replace(self, segments=segs, start_velocity=self.start_velocity / f)


PARAMETERS_PER_PIECE_EXTRA = 4
"""Numbers a piece stores besides its N weights: its goal, its start instant, its eps and its bank's time scale
(tau, beta and mu are the base bank's, scaled together by one factor; gamma is the base's)."""


def parameter_count(model: MovementModel) -> np.ndarray:
    """The numbers each DOF of ``model`` is made of, shape (D,): per piece its N weights and
    :data:`PARAMETERS_PER_PIECE_EXTRA` more, plus the DOF's start angle and start velocity. The base bank
    (N, gamma, eps_rel, beta, mu, tau range) is shared by every model and not counted."""
    N = model.params.n_primitives
    return np.array([2 + sum(len(s.pieces[d]) for s in model.segments) * (N + PARAMETERS_PER_PIECE_EXTRA)
                     for d in range(model.n_dofs)])


def _replace_dof(s: Segment, d: int, dof: tuple, *, goal: float | None = None, start: float | None = None) -> Segment:
    pieces = list(s.pieces)
    pieces[d] = dof
    g = np.array(s.goal)
    g[d] = dof[-1].goal if goal is None else goal
    st = np.array(s.start)
    if start is not None:
        st[d] = start
    return replace(s, pieces=tuple(pieces), goal=g, start=st)


# ---------------------------------------------------------------------------------------------------------------
# fitting


def _fit_piece(q, qd, theta0: float, v0: float, rate_hz: float, base: TFSParams, settings: FitSettings, *,
               jump: bool = False, sensitivity: float = 0.0, rom_rad: float = 0.0, exact: bool = False):
    """Fit one piece over samples q (L+1,) from the plan state (theta0, v0). Returns (goal, w, params, plan, v_end).

    ``exact``: the stability safeguard decides each try exactly; otherwise by its float screening
    (:func:`proofs.pieces.fit_piece_candidate`), and :func:`_fit_dof` checks the pieces it keeps exactly."""
    L = q.size - 1
    G = float(q[-1] - theta0)
    params = piece_params(base, G, L / rate_hz, settings, excursion=float(np.max(np.abs(q - theta0))), jump=jump,
                          rom_rad=rom_rad)
    cs = sensitivity
    Gs, v0s = [G], [v0]
    if cs > 0:  # two more runs, for the exit-state sensitivities d v_i(T) / d v0 and d v_i(T) / dG
        dv, dG = 1e-6 * max(1.0, abs(v0)), 1e-6 * max(1e-3, abs(G))
        Gs, v0s = [G, G, G + dG], [v0, v0 + dv, v0]
    Xs, Vs = primitive_regressors(params, Gs, n_samples=L + 1, rate_hz=rate_hz, v0=v0s)
    X, V = Xs[:, 0, :], Vs[:, 0, :]
    a = settings.velocity_weight_s
    A = np.vstack([X, a * V]) if a > 0 else X
    b = np.concatenate([q - theta0, a * qd]) if a > 0 else q - theta0
    if cs > 0:
        # The piece's exit velocity moves by (S_v . w) dv0 - (S_G . w) dtheta0 when its start state moves: rows
        # that pull both towards 0 (made dimensionless with the piece's duration T), weighted like a velocity
        # error of the piece's RMS speed on every sample.
        S_v = (Vs[-1, 1] - Vs[-1, 0]) / dv
        S_G = (Vs[-1, 2] - Vs[-1, 0]) / dG
        T = L / rate_hz
        vs = max(float(np.sqrt(np.mean(qd * qd))), 1e-3)
        c = cs * math.sqrt(L + 1) * a * vs
        A = np.vstack([A, c * S_v, c * T * S_G])
        b = np.concatenate([b, [0.0, 0.0]])
    c = settings.end_weight * math.sqrt(L + 1)
    if c > 0:  # the exit state: the next piece starts from it
        A = np.vstack([A, c * X[-1], c * settings.end_velocity_weight_s * V[-1]])
        b = np.concatenate([b, [c * (q[-1] - theta0), c * settings.end_velocity_weight_s * qd[-1]]])
    scale = float(np.mean(np.sum(A * A, axis=0)))
    base = scale if scale > 0 else 1.0
    ridge = settings.ridge_rel
    w = fit_constrained(A, b, ridge=ridge * base)
    while np.abs(w).sum() > settings.max_weight_l1 and ridge < MAX_RIDGE_REL:
        ridge *= 10.0  # more weight towards the uniform mixture (sum |w| = 1) until the bound holds
        w = fit_constrained(A, b, ridge=ridge * base)
    if settings.proved_pieces:
        from proofs.pieces import fit_piece_candidate, fit_piece_proved

        accept = fit_piece_proved if exact else fit_piece_candidate
        while not accept(w, G, params):
            if ridge >= MAX_RIDGE_REL:
                raise FitError(f"a piece of {L} samples (G = {G:.6g} rad) has no weights up to the relative ridge "
                               f"{MAX_RIDGE_REL:g} proved stable (blocked at every hold, PD servo, computed torque); "
                               "fit with proved_pieces=False to keep pieces tfs verify may refute")
            ridge *= SAFEGUARD_RIDGE_STEP  # towards the uniform mixture, whose positive weights are proved
            w = fit_constrained(A, b, ridge=ridge * base)
    elif settings.stable_weights:
        from proofs.tier2 import weights_locally_stable

        while ridge < MAX_RIDGE_REL and not weights_locally_stable(w, G, params):
            ridge *= 10.0  # towards the uniform mixture, whose blocked-robot equilibrium is stable (w_i > 0)
            w = fit_constrained(A, b, ridge=ridge * base)
    return float(q[-1]), w, params, theta0 + X @ w, float(V[-1] @ w)


def _chain(pieces, theta0: float, v0: float, rate_hz: float) -> np.ndarray:
    """Replay of one DOF's fitted pieces (k0, k1, goal, w, params) from (theta0, v0), as the replay does it."""
    run = run_chain([ChainPiece(t_start_s=k0 / rate_hz, goal=goal, weights=w, params=params)
                     for k0, k1, goal, w, params in pieces],
                    theta0=theta0, v0=v0, rate_hz=rate_hz, n_steps=pieces[-1][1], t0_s=0.0)
    return run.theta


def _fit_dof(q, qd, cuts, rate_hz: float, base: TFSParams, settings: FitSettings, v_start: float,
             jumps: frozenset = frozenset(), *, noise_rad: float = 0.0):
    """:func:`_fit_dof_tries`, and the stability safeguard's exact check of every piece kept: the tries screen
    their pieces in floats (fast); should a kept piece fail the exact check, the DOF is fitted again with every
    try decided exactly (no piece is kept unproved)."""
    pieces, plan = _fit_dof_tries(q, qd, cuts, rate_hz, base, settings, v_start, jumps, noise_rad=noise_rad)
    if settings.proved_pieces and not _pieces_proved(pieces, plan):
        pieces, plan = _fit_dof_tries(q, qd, cuts, rate_hz, base, settings, v_start, jumps, noise_rad=noise_rad,
                                      exact=True)
        if not _pieces_proved(pieces, plan):  # pragma: no cover - every exact try was proved where it was made
            raise FitError("a fitted piece failed the exact stability check after an exact refit")
    return pieces, plan


def _pieces_proved(pieces, plan) -> bool:
    """Every piece (k0, k1, goal, w, params) proved stable exactly, at the fit's G = goal - plan[k0]."""
    from proofs.pieces import fit_piece_proved

    return all(fit_piece_proved(w, goal - float(plan[k0]), params) for k0, _, goal, w, params in pieces)


def _fit_dof_tries(q, qd, cuts, rate_hz: float, base: TFSParams, settings: FitSettings, v_start: float,
                   jumps: frozenset = frozenset(), *, noise_rad: float = 0.0, exact: bool = False):
    """Sequential fit of one DOF, checked for conditioning. Returns (pieces (k0, k1, goal, w, params), plan (T,)).

    Conditioning: a chain of short pieces with large weights can amplify a tiny change of its start state
    (measured: 1e-6 rad at the start of ADL005DL3's left shoulder abduction became 17000 rad with 0.03 s pieces).
    While :func:`chain_gain` exceeds ``perturbation_gain_max`` the DOF is refitted, with the exit-sensitivity rows
    (weight ``sensitivity_weight``, then 3x), with sum |w| bounded by :data:`BOUNDED_WEIGHT_L1` (kept if within
    twice the error of the tries before), then with twice the shortest split, up to 16x, and last with the weights
    bounded by :data:`SAFE_WEIGHT_L1` (module docstring); when none meets the bound, the best conditioned of the
    accurate tries is kept. ``exact``: the safeguard of ``proved_pieces`` decides each piece exactly.
    """
    rom = float(q.max() - q.min())
    min_split_s = settings.min_split_s
    cw = settings.sensitivity_weight
    cs = (0.0, cw, 3 * cw) if cw > 0 else (0.0,)
    ordinary = [(min_split_s * 2 ** k, c, settings) for k in range(5) for c in cs]
    # weights bounded tighter: a chain of mixtures closer to convex carries a perturbation with less amplification
    bounded = [(min_split_s, cs[-1], replace(settings, max_weight_l1=b)) for b in BOUNDED_WEIGHT_L1
               if b < settings.max_weight_l1]
    # last resort: weights held near a convex mixture, whose chains carry a perturbation without amplifying it
    tries = ordinary[:len(cs)] + bounded + ordinary[len(cs):] + [
        (min_split_s * 16, cs[-1], replace(settings, max_weight_l1=SAFE_WEIGHT_L1))]
    floor = max(settings.refine_tolerance_rel * rom, settings.refine_tolerance_abs_rad, noise_rad)
    tried = []
    memo: dict = {}  # tries share pieces (the same range from the same state): each is fitted and mapped once
    for min_split_s, c, s in tries:
        pieces, plan = _fit_dof_once(q, qd, cuts, rate_hz, base, s, v_start, min_split_s, jumps, c,
                                     noise_rad=noise_rad, memo=memo, exact=exact)
        gain = 1.0 if len(pieces) <= 1 else chain_gain(pieces, float(q[0]), v_start, rate_hz, rom, memo=memo)
        rmse = float(np.sqrt(np.mean((plan - q) ** 2)))
        if gain <= settings.perturbation_gain_max and (s is settings or rmse <= _enough(tried, floor)):
            return pieces, plan
        tried.append((gain, rmse, pieces, plan))
    # no try met the bound within the accuracy of the others: among the tries accurate enough (within the
    # refinement tolerance, or twice the best one that does not run away; the last resort's bounded weights
    # condition every chain, but may fit far worse), the most accurate one that meets the bound; else the try whose
    # replay is expected closest to the recording: its fit error plus the stepper's error amplified by its gain
    finite = [t for t in tried if math.isfinite(t[0])]
    if not finite:
        return min(tried, key=lambda t: t[1])[2:]
    enough = _enough(finite, floor)
    near = [t for t in finite if t[1] <= enough + 1e-12]
    meeting = [t for t in near if t[0] <= settings.perturbation_gain_max]
    if meeting:
        return min(meeting, key=lambda t: t[1])[2:]
    return min(finite, key=lambda t: t[1] + t[0] * REPLAY_ERROR_PER_GAIN_RAD)[2:]


REPLAY_ERROR_PER_GAIN_RAD = 3.0 * DEFAULT_TOLERANCE_RAD
"""The stepper's global error in a replay per unit of chain gain [rad]: about 3x its local tolerance (measured
against cvodes on the paper's movement, tfs.stepper). The gain multiplies it into the replay's error."""


def _enough(tried, floor: float) -> float:
    """The RMSE [rad] a try may have and still count as accurate: the floor (refinement tolerance, noise), or
    twice the best of the tries that do not run away."""
    finite = [t[1] for t in tried if math.isfinite(t[0])]
    return max(2.0 * min(finite), floor) if finite else floor


BOUNDED_WEIGHT_L1 = (16.0, 8.0)
"""sum |w| bounds of the refits tried after the sensitivity rows, before longer pieces (module docstring)."""

SAFE_WEIGHT_L1 = 2.0
"""sum |w| of the last-resort refit of a DOF whose chain no other try conditions (module docstring)."""

GAIN_TIME_S = 0.1
"""A start-velocity perturbation dv is compared with a start-angle perturbation of dv * GAIN_TIME_S [s]."""


def chain_gain(pieces, theta0: float, v0: float, rate_hz: float, rom_rad: float, *, memo: dict | None = None
               ) -> float:
    """How much a DOF's chain of pieces amplifies a perturbation of its state anywhere along it (inf: it runs away).

    Each piece is run from the chain's state at its start, and from that state with the angle moved by d and with
    the velocity moved by d / GAIN_TIME_S, d = 1e-3 x the piece's scale sqrt(eps / eps_rel) (small enough to stay
    linear, far above the stepper's tolerance): that gives the piece's 2x2 map M_j of (theta, GAIN_TIME_S theta')
    from its start to its end, and the largest change of the plan inside it, g_j, per unit perturbation. A
    perturbation entering at piece j (a step's error, the robot's tracking error) moves the plan inside piece k by
    up to g_k ||M_(k-1) ... M_j||; the gain is the largest of these. 1 means a perturbation is carried, not
    amplified. ``rom_rad`` floors d at 1e-6 of the range of motion. ``memo``: a dict that keeps each piece's map
    between calls on chains that share pieces.
    """
    th, v = float(theta0), float(v0)
    maps, inside = [], []
    memo = {} if memo is None else memo
    for k0, k1, goal, w, params in pieces:
        key = ("map", k0, k1, goal, w.tobytes(), id(params), th, v, rom_rad)
        if key not in memo:
            memo[key] = (params, _piece_map(k0, k1, goal, w, params, th, v, rate_hz, rom_rad))
        found = memo[key][1]
        if found is None:  # the piece runs away
            return math.inf
        M, g, th, v = found
        maps.append(M)
        inside.append(g)
    gain = 0.0
    for j in range(len(maps)):
        P = np.eye(2)
        for k in range(j, len(maps)):
            gain = max(gain, inside[k] * float(np.linalg.norm(P, 2)))
            P = maps[k] @ P
            if not np.all(np.isfinite(P)):
                return math.inf
    return gain


def _piece_map(k0, k1, goal, w, params, th, v, rate_hz, rom_rad):
    """One piece's part of :func:`chain_gain` from the chain state (th, v): (M, g, theta_end, v_end), None if it
    runs away."""
    piece = [ChainPiece(t_start_s=k0 / rate_hz, goal=goal, weights=w, params=params)]
    d = max(1e-3 * math.sqrt(params.eps / DEFAULT_FIT.eps_rel), 1e-6 * rom_rad, 1e-9)
    runs = []
    try:
        for dth, dv in ((0.0, 0.0), (d, 0.0), (0.0, d / GAIN_TIME_S)):
            runs.append(run_chain(piece, theta0=th + dth, v0=v + dv, rate_hz=rate_hz, n_steps=k1 - k0,
                                  t0_s=k0 / rate_hz))
    except StepperError:
        return None
    base, a, b = runs
    if not all(np.all(np.isfinite(r.theta)) for r in runs):
        return None
    M = np.array([[a.theta[-1] - base.theta[-1], b.theta[-1] - base.theta[-1]],
                  [GAIN_TIME_S * (a.theta_dot[-1] - base.theta_dot[-1]),
                   GAIN_TIME_S * (b.theta_dot[-1] - base.theta_dot[-1])]]) / d
    g = max(float(np.max(np.abs(a.theta - base.theta))), float(np.max(np.abs(b.theta - base.theta)))) / d
    return M, g, float(base.theta[-1]), float(base.theta_dot[-1])


def _fit_dof_once(q, qd, cuts, rate_hz, base, settings, v_start, min_split_s, jumps=frozenset(),
                  sensitivity: float = 0.0, *, noise_rad: float = 0.0, memo: dict | None = None,
                  exact: bool = False):
    plan = np.empty_like(q)
    rom = float(q.max() - q.min())
    tol = max(settings.refine_tolerance_rel * rom, settings.refine_tolerance_abs_rad, noise_rad)
    min_split = max(2, int(round(min_split_s * rate_hz)))
    memo = {} if memo is None else memo

    def fit_range(k0, k1, th, thd):
        """Pieces over samples k0..k1 from the plan state (th, thd): (pieces, plan, sse, theta_end, v_end)."""
        jump = k1 == k0 + 1 and k0 in jumps
        key = ("piece", k0, k1, th, thd, sensitivity, id(settings), exact)
        if key not in memo:
            memo[key] = (settings, _fit_piece(q[k0:k1 + 1], qd[k0:k1 + 1], th, thd, rate_hz, base, settings,
                                              jump=jump, sensitivity=sensitivity, rom_rad=rom, exact=exact))
        goal, w, params, seg, v_end = memo[key][1]
        sse = float(np.sum((seg - q[k0:k1 + 1]) ** 2))
        single = ([(k0, k1, goal, w, params)], seg, sse, float(seg[-1]), v_end)
        if math.sqrt(sse / (k1 - k0 + 1)) > tol and k1 - k0 >= 2 * min_split:
            km = k0 + min_split + int(np.argmin(np.abs(qd[k0 + min_split:k1 - min_split + 1])))
            left = fit_range(k0, km, th, thd)
            right = fit_range(km, k1, left[3], left[4])
            # sample km ends the left part and starts the right one: counted once
            split_sse = left[2] + right[2] - float((right[1][0] - q[km]) ** 2)
            if split_sse < sse:  # a split that fits worse (its second half starting from a poor state) is undone
                return left[0] + right[0], np.concatenate([left[1], right[1][1:]]), split_sse, right[3], right[4]
        return single

    th, thd = float(q[0]), float(v_start)
    out = []
    for k0, k1 in zip(cuts[:-1], cuts[1:]):
        pieces, seg, _, th, thd = fit_range(int(k0), int(k1), th, thd)
        plan[int(k0):int(k1) + 1] = seg
        out.extend(pieces)
    return out, plan


def find_jumps(Q, rate_hz: float, jump_speed_rad_s: float) -> np.ndarray:
    """Sample intervals k (from sample k to k + 1) over which some DOF moves faster than ``jump_speed_rad_s``.

    Q : ndarray, shape (T, D) [rad]; rate_hz [Hz]. Returns the sorted ks (int array).
    """
    speed = np.abs(np.diff(np.asarray(Q, dtype=float), axis=0)) * float(rate_hz)
    return np.flatnonzero(np.any(speed > jump_speed_rad_s, axis=1))


def stretch_velocity(Q, rate_hz: float, window_s: float, jumps) -> np.ndarray:
    """Savitzky-Golay velocity [rad/s] of Q (T, D), taken separately on each stretch between jump intervals.

    A differentiator window that straddles a jump would smear it into large velocities on both sides; a stretch
    too short for the window gets finite differences (and a single sample zero velocity).
    """
    Q = np.asarray(Q, dtype=float)
    T = Q.shape[0]
    starts = [0] + [int(k) + 1 for k in jumps]
    ends = [int(k) + 1 for k in jumps] + [T]
    out = np.zeros_like(Q)
    for a, b in zip(starts, ends):
        if b - a < 2:
            continue
        try:
            out[a:b] = savgol_velocity(Q[a:b], rate_hz, window_s=window_s)
        except ValueError:  # shorter than the window
            out[a:b] = np.gradient(Q[a:b], 1.0 / rate_hz, axis=0)
    return out


MAX_FAST_STEP_FRACTION = 0.5
"""A recording in which more than this fraction of the steps of every DOF is faster than
:data:`tfs.recording.SPIKE_SPEED_RAD_S` (2000 deg/s) is no human movement at its stated rate: the rate (or the
time column's unit) is wrong, and the fit refuses it instead of fitting a movement a thousand times too fast."""


def _check_sampling(recording, where: str) -> None:
    """Refuse a recording whose sampling rate cannot be right (a time column in milliseconds, a wrong --rate)."""
    from .stepper import MAX_RATE_HZ, MIN_RATE_HZ

    rate = float(recording.rate_hz)
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        hint = ("; is the time column in milliseconds? it must be in seconds" if rate < MIN_RATE_HZ else "")
        raise FitError(f"{where}: sampled at {rate:g} Hz (time step {1.0 / rate:g} s), outside the {MIN_RATE_HZ:g} to "
                       f"{MAX_RATE_HZ:g} Hz a movement model is stepped at{hint}")
    speed = np.abs(np.diff(np.asarray(recording.angles_rad, dtype=float), axis=0)) * rate
    if speed.shape[0] >= 2:
        fast = np.mean(speed > SPIKE_SPEED_RAD_S, axis=0)
        if np.all(fast > MAX_FAST_STEP_FRACTION):
            raise FitError(f"{where}: at {rate:g} Hz, {100 * float(fast.min()):.0f} % or more of every DOF's steps "
                           f"are faster than {math.degrees(SPIKE_SPEED_RAD_S):.0f} deg/s, which no human joint "
                           "moves: the sampling rate is wrong (check --rate, or that the time column is in seconds)")


def fit_model(recording, *, settings: FitSettings = DEFAULT_FIT, params: TFSParams = PAPER,
              source: str | None = None, force: bool = False) -> MovementModel:
    """Fit a multi-joint movement model to a recording (module docstring).

    Parameters
    ----------
    recording : tfs.recording.Recording — joint angles ``angles_rad`` (T, D) at a uniform ``rate_hz``.
    settings : FitSettings
    params : TFSParams — the base bank (paper's by default).
    source : str, optional — provenance path (default ``recording.source``).
    force : bool — return a model that fails the fit check (:func:`fit_problems`) with a warning instead of
        raising :class:`FitError`.

    A DOF whose noise level (:func:`tfs.noise.noise_sigma_rad`) is above ``settings.noise_floor_rad`` is fitted
    smoothed (:func:`tfs.noise.smooth_to_noise`), and its pieces are not split below the noise left.

    Returns
    -------
    MovementModel — its replay at any rate is the converged solution the fit matched to the recording.
    """
    raw = np.asarray(recording.angles_rad, dtype=float)
    _check_sampling(recording, recording.source if source is None else source)
    # The median-step rate of float time stamps is off by round-off (99.99999999999991 Hz for 100 Hz files): the
    # model keeps the rate rounded to 1e-9 relative, so that piece instants are whole sample counts / rate.
    rate = float(recording.rate_hz)
    rate = float(np.round(rate, max(0, 9 - int(math.floor(math.log10(rate))))))
    T, D = raw.shape
    seg_settings = settings.segmentation
    where = recording.source if source is None else source
    sigma = noise_sigma_rad(raw) if T >= 4 else np.zeros(D)
    Q = raw.copy()
    windows = [1] * D
    for d in range(D):
        if sigma[d] > settings.noise_floor_rad:
            Q[:, d], windows[d] = smooth_to_noise(raw[:, d], float(sigma[d]))
    jumps = find_jumps(Q, rate, settings.jump_speed_rad_s)
    if jumps.size:
        worst = np.abs(np.diff(Q, axis=0))[jumps]
        names = sorted({recording.joint_names[d] for d in np.flatnonzero(np.any(worst * rate > settings.jump_speed_rad_s, axis=0))})
        warnings.warn(f"{where}: {', '.join(names)} jump(s) by up to {math.degrees(float(worst.max())):.1f} deg in one "
                      f"sample (faster than {settings.jump_speed_rad_s:g} rad/s) between rows "
                      f"{format_ranges(jumps.tolist())} and the next (a tracking artefact, most likely); each jump is "
                      "fitted as a piece of its own with the bank time-scaled to one sample",
                      RecordingWarning, stacklevel=2)
        Qd = stretch_velocity(Q, rate, seg_settings.velocity_window_s, jumps)
    else:
        Qd = savgol_velocity(Q, rate, window_s=seg_settings.velocity_window_s)
    seg = segment(Q, rate, seg_settings, theta_dot=Qd)
    v_start = Qd[0] if settings.use_start_velocity else np.zeros(D)
    jump_cuts = np.concatenate([jumps, jumps + 1]).astype(int)
    # a piece that fits within the noise left in the signal is not split further
    noise_left = [float(sigma[d]) * _smoothed_noise_gain(windows[d]) if sigma[d] > settings.noise_floor_rad else 0.0
                  for d in range(D)]
    fits = [_fit_dof(Q[:, d], Qd[:, d], np.union1d(seg.dof_boundaries[d], jump_cuts), rate, params, settings,
                     float(v_start[d]), frozenset(int(k) for k in jumps), noise_rad=noise_left[d])
            for d in range(D)]
    per_dof = [f[0] for f in fits]
    plan = np.column_stack([f[1] for f in fits])
    segments = []
    for b0, b1 in zip(seg.boundaries[:-1], seg.boundaries[1:]):
        pieces = []
        for d in range(D):
            pieces.append(tuple(Piece(t_start_s=k0 / rate, duration_s=(k1 - k0) / rate, goal=goal, weights=w,
                                      params=p)
                                for k0, k1, goal, w, p in per_dof[d] if b0 <= k0 < b1))
        segments.append(Segment(t_start_s=b0 / rate, duration_s=(b1 - b0) / rate, start=Q[b0], goal=Q[b1],
                                pieces=tuple(pieces)))
    rom = np.ptp(raw, axis=0)
    rmse = np.sqrt(np.mean((plan - raw) ** 2, axis=0))
    provenance = {
        "source": str(recording.source if source is None else source),
        "sha256": recording.sha256(),
        "n_samples": int(T),
        "software": f"tfs {__version__}",
        "noise_sigma_rad": [float(s) for s in sigma],
        "smoothing_window_samples": [int(w) for w in windows],
        "fit_rmse_rad": [float(e) for e in rmse],
    }
    model = MovementModel(joint_names=tuple(recording.joint_names), rate_hz=rate, start=Q[0], start_velocity=v_start,
                          segments=tuple(segments), params=params, fit=settings, provenance=provenance)
    problems = fit_problems(raw, plan, sigma, settings, joint_names=recording.joint_names,
                            boundaries=seg.boundaries, rate_hz=rate)
    if problems:
        text = f"{where}: the fitted model does not reproduce its recording: " + "; ".join(problems)
        if not force:
            raise FitError(text + ". Check the recording (noise, gaps, artefacts) or the fit settings; pass "
                           "force=True (tfs fit --force) to keep the model anyway")
        warnings.warn(text + " (kept: force=True)", FitWarning, stacklevel=2)
    return model


def _smoothed_noise_gain(window: int) -> float:
    """Standard deviation of white noise after the smoothing of :func:`tfs.noise.smooth_to_noise` [-]."""
    if window <= 1:
        return 1.0
    from scipy.signal import savgol_coeffs

    return float(np.sqrt(np.sum(savgol_coeffs(window, SMOOTH_POLYORDER) ** 2)))


def fit_problems(recorded, plan, sigma_rad, settings: FitSettings, *, joint_names, boundaries, rate_hz) -> list:
    """What is wrong with a fit, one message per DOF (empty: none), against the documented bounds.

    A DOF fails when its plan misses the recording by an RMSE above ``max(max_error_rel * ROM, 3 sigma)`` (sigma:
    its noise level) or leaves the recorded range by more than ``range_margin_rel * ROM + 3 sigma + 1 mrad``
    (a divergent fit is caught here). recorded, plan: (T, D) [rad]; boundaries: segment cuts [samples].
    """
    out = []
    rom = np.ptp(recorded, axis=0)
    for d, name in enumerate(joint_names):
        err = plan[:, d] - recorded[:, d]
        if not np.all(np.isfinite(err)):
            out.append(f"{name}: the plan is not finite")
            continue
        rmse = float(np.sqrt(np.mean(err ** 2)))
        bound = max(settings.max_error_rel * float(rom[d]), 3.0 * float(sigma_rad[d]), 1e-6)
        margin = settings.range_margin_rel * float(rom[d]) + 3.0 * float(sigma_rad[d]) + 1e-3
        lo, hi = float(recorded[:, d].min()) - margin, float(recorded[:, d].max()) + margin
        k = int(np.argmax(np.abs(err)))
        seg = int(np.searchsorted(np.asarray(boundaries), k, side="right")) - 1
        where = f"segment {max(seg, 0)} (t = {k / rate_hz:.2f} s)"
        if rmse > bound:
            pct = f"{100 * rmse / rom[d]:.2f} % of its range" if rom[d] > 0 else f"{rmse:.3g} rad"
            out.append(f"{name}: RMSE {pct}, above the bound of {100 * settings.max_error_rel:g} % (worst in {where})")
        elif plan[:, d].min() < lo or plan[:, d].max() > hi:
            out.append(f"{name}: the plan leaves the recorded range [{lo:.3f}, {hi:.3f}] rad, reaching "
                       f"{plan[k, d]:.3f} rad in {where}")
    return out


# ---------------------------------------------------------------------------------------------------------------
# JSON


def model_to_dict(model: MovementModel) -> dict:
    """The JSON object of a model (format, version, parameters, fit settings, provenance, segments)."""

    def piece(p: Piece) -> dict:
        return {"t_start_s": p.t_start_s, "duration_s": p.duration_s, "goal": p.goal,
                "weights": p.weights.tolist(), "params": p.params.to_dict()}

    return {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "joint_names": list(model.joint_names),
        "rate_hz": model.rate_hz,
        "start": model.start.tolist(),
        "start_velocity": model.start_velocity.tolist(),
        "params": model.params.to_dict(),
        "fit": model.fit.to_dict(),
        "provenance": dict(model.provenance),
        "segments": [
            {"t_start_s": s.t_start_s, "duration_s": s.duration_s, "start": s.start.tolist(), "goal": s.goal.tolist(),
             "pieces": [[piece(p) for p in dof] for dof in s.pieces]}
            for s in model.segments
        ],
    }


def _get(obj: dict, key: str, where: str, kind=None):
    if not isinstance(obj, dict):
        raise ModelError(f"{where} must be a JSON object, got {type(obj).__name__}")
    if key not in obj:
        raise ModelError(f"{where}: missing field {key!r}")
    value = obj[key]
    if kind is not None and not isinstance(value, kind):
        raise ModelError(f"{where}.{key} must be {getattr(kind, '__name__', kind)}, got {type(value).__name__}")
    return value


def _known(obj: dict, keys: set, where: str) -> None:
    unknown = sorted(set(obj) - keys)
    if unknown:
        raise ModelError(f"{where}: unknown field(s) {unknown}")


def model_from_dict(data: dict, *, where: str = "model") -> MovementModel:
    """Validate and build a model from its JSON object; raises :class:`ModelError` naming the bad field."""
    fmt = _get(data, "format", where)
    if fmt != MODEL_FORMAT:
        raise ModelError(f"{where}: format is {fmt!r}, expected {MODEL_FORMAT!r} (not a TFS movement model)")
    version = _get(data, "version", where)
    if version != MODEL_VERSION or isinstance(version, bool):
        raise ModelError(f"{where}: unknown model version {version!r}; this is tfs {__version__}, which reads "
                         f"version {MODEL_VERSION}; upgrade tfs or refit the model")
    _known(data, {"format", "version", "joint_names", "rate_hz", "start", "start_velocity", "params", "fit",
                  "provenance", "segments"}, where)
    try:
        params = TFSParams.from_dict(_get(data, "params", where, dict))
        fit = FitSettings.from_dict(_get(data, "fit", where, dict))
        segs = []
        for k, s in enumerate(_get(data, "segments", where, list)):
            sw = f"{where}.segments[{k}]"
            _known(s, {"t_start_s", "duration_s", "start", "goal", "pieces"}, sw)
            dofs = []
            for d, dof in enumerate(_get(s, "pieces", sw, list)):
                if not isinstance(dof, list):
                    raise ModelError(f"{sw}.pieces[{d}] must be a list of pieces")
                plist = []
                for j, p in enumerate(dof):
                    pw = f"{sw}.pieces[{d}][{j}]"
                    _known(p, {"t_start_s", "duration_s", "goal", "weights", "params"}, pw)
                    try:
                        plist.append(Piece(t_start_s=_get(p, "t_start_s", pw), duration_s=_get(p, "duration_s", pw),
                                           goal=_get(p, "goal", pw), weights=_get(p, "weights", pw, list),
                                           params=TFSParams.from_dict(_get(p, "params", pw, dict))))
                    except (ModelError, ParameterError, TypeError) as exc:
                        raise ModelError(f"{pw}: {exc}") from None
                dofs.append(tuple(plist))
            try:
                segs.append(Segment(t_start_s=_get(s, "t_start_s", sw), duration_s=_get(s, "duration_s", sw),
                                    start=_get(s, "start", sw, list), goal=_get(s, "goal", sw, list),
                                    pieces=tuple(dofs)))
            except (ModelError, TypeError, ValueError) as exc:
                raise ModelError(f"{sw}: {exc}") from None
        return MovementModel(joint_names=tuple(_get(data, "joint_names", where, list)),
                             rate_hz=_get(data, "rate_hz", where), start=_get(data, "start", where, list),
                             start_velocity=_get(data, "start_velocity", where, list), segments=tuple(segs),
                             params=params, fit=fit, provenance=_get(data, "provenance", where, dict))
    except (ParameterError, ModelError, TypeError, ValueError) as exc:  # every message names the file
        raise (exc if str(exc).startswith(where) else ModelError(f"{where}: {exc}")) from None


def save_model(model: MovementModel, path: str | os.PathLike) -> Path:
    """Write ``model`` as JSON (floats as shortest round-trip repr: load gives identical numbers)."""
    if not isinstance(model, MovementModel):
        raise ModelError(f"save_model needs a MovementModel, got {type(model).__name__}")
    return atomic_write(path, json.dumps(model_to_dict(model), indent=1, allow_nan=False) + "\n")


def load_model(path: str | os.PathLike) -> MovementModel:
    """Read and validate a model file written by :func:`save_model`; raises :class:`ModelError` with the reason."""
    p = str(path)
    try:
        data = load_json(p, what="model file")
    except FileNotFoundError:
        raise ModelError(f"{p}: model file not found") from None
    except ValueError as exc:
        raise ModelError(str(exc)) from None
    return model_from_dict(data, where=p)
