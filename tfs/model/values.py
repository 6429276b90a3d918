"""Movement models as values: pieces, segments and the multi-joint model (paper §2.2, §3.4, §4).

A :class:`MovementModel` is an immutable value: the sequence of :class:`Segment` s cut at the zero-velocity
points of the whole movement (:mod:`tfs.segmentation`), each with its start posture and its goal posture (the
subgoal), start time and duration; inside a segment every DOF is a short sequence of :class:`Piece` s (its own
sub-goals at its turning points and rests), each a mixture of N primitives with its goal, its N weights and the
parameters it was fitted with. A DOF that is monotonic over a segment has one piece: then the segment is
exactly the paper's (start, goal G, weights). Every field is validated on construction; the modifications of
paper §4 (new goals, a new start, another speed) return new models. Replay is :mod:`tfs.replay`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..params import PAPER, TFSParams
from ..recording import implausible_angle
from .errors import ModelError, check_array, check_real
from .settings import DEFAULT_FIT, FitSettings

__all__ = ["Piece", "Segment", "MovementModel", "parameter_count", "SUM_W_TOL", "TIME_TOL_S",
           "PARAMETERS_PER_PIECE_EXTRA"]

SUM_W_TOL = 1e-6
"""|sum w - 1| allowed in a model: the constrained fit gives 1e-15; more means an edited or corrupt file."""

TIME_TOL_S = 1e-9
"""Pieces and segments must tile time to this accuracy [s] (times are sample counts / rate, float round-off)."""


@dataclass(frozen=True, kw_only=True)
class Piece:
    """One DOF's mixture towards one sub-goal (eqs. 1-4).

    At the switch into the piece (time ``t_start_s``) the primitives restart at x_i = 0 with v_i = theta'
    (continuity), and run towards ``G = goal - theta(t_start)``.

    Attributes
    ----------
    t_start_s : float
        Start time from the model's origin [s].
    duration_s : float
        > 0 [s].
    goal : float
        The sub-goal, an absolute joint angle [rad].
    weights : ndarray, shape (N,)
        w_i, summing to 1 (within :data:`SUM_W_TOL`).
    params : TFSParams
        The parameters the piece was fitted with and is replayed with.
    """

    t_start_s: float
    duration_s: float
    goal: float
    weights: np.ndarray
    params: TFSParams

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_start_s", check_real("Piece.t_start_s", self.t_start_s))
        d = check_real("Piece.duration_s", self.duration_s)
        if d <= 0:
            raise ModelError(f"a piece must end after it starts: duration_s = {d!r} at t = {self.t_start_s} s")
        object.__setattr__(self, "duration_s", d)
        object.__setattr__(self, "goal", check_real("Piece.goal", self.goal))
        if not isinstance(self.params, TFSParams):
            raise ModelError(f"Piece.params must be TFSParams, got {type(self.params).__name__}")
        n = self.params.n_primitives
        w = np.asarray(self.weights, dtype=float)
        if w.shape != (n,):
            raise ModelError(f"piece at t = {self.t_start_s:.6g} s: weights must have length n_primitives = {n}, "
                             f"got shape {w.shape}")
        w = check_array("Piece.weights", w, (n,))
        if abs(float(w.sum()) - 1.0) > SUM_W_TOL:
            raise ModelError(f"piece at t = {self.t_start_s:.6g} s: sum of weights is {w.sum():.9g}, must be 1 "
                             f"within {SUM_W_TOL:g} (the attractor is at G only for sum w = 1)")
        object.__setattr__(self, "weights", w)

    @property
    def t_end_s(self) -> float:
        """End time [s]."""
        return self.t_start_s + self.duration_s


@dataclass(frozen=True, kw_only=True)
class Segment:
    """One segment between zero-velocity points of the whole movement.

    Attributes
    ----------
    t_start_s : float
        [s].
    duration_s : float
        > 0 [s].
    start : ndarray, shape (D,)
        Posture at the segment's start [rad] (recorded; the replay starts from the plan).
    goal : ndarray, shape (D,)
        The segment's subgoal posture [rad] (the last piece's goal of each DOF).
    pieces : tuple of D tuples of Piece
        Per DOF, pieces tiling [t_start_s, t_start_s + duration_s].
    """

    t_start_s: float
    duration_s: float
    start: np.ndarray
    goal: np.ndarray
    pieces: tuple

    def __post_init__(self) -> None:
        t0 = check_real("Segment.t_start_s", self.t_start_s)
        dur = check_real("Segment.duration_s", self.duration_s)
        if dur <= 0:
            raise ModelError(f"a segment must end after it starts: duration_s = {dur!r} at t = {t0} s")
        object.__setattr__(self, "t_start_s", t0)
        object.__setattr__(self, "duration_s", dur)
        pieces = tuple(tuple(p) for p in self.pieces)
        D = len(pieces)
        if D < 1:
            raise ModelError("a segment needs pieces for at least one DOF")
        object.__setattr__(self, "start", check_array("Segment.start", self.start, (D,)))
        goal = check_array("Segment.goal", self.goal, (D,))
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
        """End time [s]."""
        return self.t_start_s + self.duration_s

    @property
    def n_dofs(self) -> int:
        """Number of DOFs D."""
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
    joint_names : tuple of str
        The D DOF names, unique.
    rate_hz : float
        Sampling rate of the recording it was fitted on [Hz] (replay at this rate is exact).
    start : ndarray, shape (D,)
        Start posture [rad].
    start_velocity : ndarray, shape (D,)
        Start velocity [rad/s].
    segments : tuple of Segment
        Contiguous in time, the first starting at t = 0.
    params : TFSParams
        The base parameters (each piece stores the ones it uses).
    fit : FitSettings
        The settings it was fitted with.
    provenance : dict
        Source path, its sha256, software version (JSON-serialisable values).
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
        object.__setattr__(self, "rate_hz", check_real("MovementModel.rate_hz", self.rate_hz, positive=True))
        object.__setattr__(self, "start", check_array("MovementModel.start", self.start, (D,)))
        object.__setattr__(self, "start_velocity",
                           check_array("MovementModel.start_velocity", self.start_velocity, (D,)))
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
                goals = [("the goal", s.goal[d])] + [(f"piece {j}'s goal", p.goal) for j, p in enumerate(dof)]
                for what, goal in goals:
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
        """Number of DOFs D."""
        return len(self.joint_names)

    @property
    def duration_s(self) -> float:
        """Duration of the whole movement [s]."""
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
        """Index of a DOF given by name or index; :class:`ModelError` when there is no such DOF."""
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

        The sub-goals of the segment (and of the next one, whose start moves) are remapped affinely, so every
        piece keeps its normalised shape; a goal equal to the start is well defined (all pieces then have
        G = 0 up to the pieces' own out-and-back moves).

        Parameters
        ----------
        goals : dict
            DOF name (or index) -> new goal angle [rad], absolute.
        segment : int
            Which segment's goal (Python indexing; -1: the final posture).

        Returns
        -------
        MovementModel
        """
        K = len(self.segments)
        k = segment + K if segment < 0 else segment
        if not 0 <= k < K:
            raise ModelError(f"segment {segment} out of range for {K} segments")
        segs = list(self.segments)
        for key, value in goals.items():
            d = self.dof_index(key)
            new = check_real(f"goal of {self.joint_names[d]}", value)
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
        """A model that starts from another posture, converging to the same subgoals.

        The first segment's sub-goals are remapped affinely (its goal fixed), so its pieces keep their shape.

        Parameters
        ----------
        start : array_like, shape (D,)
            The new start posture [rad].

        Returns
        -------
        MovementModel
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

        Parameters
        ----------
        factor : float
            > 0.

        Returns
        -------
        MovementModel
        """
        f = check_real("time scale factor", factor, positive=True)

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
    """The numbers each DOF of ``model`` is made of.

    Per piece its N weights and :data:`PARAMETERS_PER_PIECE_EXTRA` more, plus the DOF's start angle and start
    velocity. The base bank (N, gamma, eps_rel, beta, mu, tau range) is shared by every model and not counted.

    Parameters
    ----------
    model : MovementModel
        The model.

    Returns
    -------
    ndarray of int, shape (D,)
    """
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
