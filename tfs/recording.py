"""Recorded joint-angle trajectories: the validated input of learning and segmentation.

A :class:`Recording` is an immutable value: sample times [s], joint names and joint angles [rad], plus where
it came from. Construction validates everything later stages rely on, so a Recording that exists is usable:

- shapes agree (``time_s`` is (n_samples,), ``angles_rad`` is (n_samples, n_dofs), one name per column);
- no NaN/inf samples (the error names the column and the sample ranges);
- time stamps strictly increasing, without gaps (a step larger than :data:`GAP_FACTOR` times the median step);
- joint names unique and non-empty; at least ``min_samples`` samples (default 10);
- angle wraps (a jump of more than pi rad, 180 deg, between consecutive samples, as Euler angles produce at
  +-180 deg) are unwrapped with :func:`numpy.unwrap`; each unwrap is reported with a :class:`RecordingWarning`
  and recorded in :attr:`Recording.notes`.

The declared unit is checked where it is declared (:meth:`Recording.from_array`, :func:`tfs.io_csv.read_csv`):
a column said to be in radians whose first sample exceeds :data:`MAX_PLAUSIBLE_RAD` in magnitude (7 rad,
401 deg) or whose range exceeds it (more than any anatomical joint range) is rejected with the advice to pass
``unit='deg'`` (``--unit deg``). The first sample and the range, not max |value|, are tested so that an
unwrapped recording (np.unwrap keeps the first sample and adds multiples of 2*pi) can be written and read back.

Canonical arm DOF names (the paper's four DOFs per arm, §3.4) are :data:`ARM_DOFS_RIGHT` and
:data:`ARM_DOFS_LEFT`; dataset loaders (:mod:`tfs.datasets`) map their columns onto them.

Sample indices in error messages are 0-based positions in the arrays ("samples 40-51"); file readers translate
them into file lines.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

__all__ = [
    "ARM_DOFS_LEFT",
    "ARM_DOFS_RIGHT",
    "GAP_FACTOR",
    "MAX_PLAUSIBLE_RAD",
    "MIN_SAMPLES",
    "MissingJointsError",
    "Recording",
    "RecordingError",
    "RecordingWarning",
    "SPIKE_SPEED_RAD_S",
    "format_ranges",
    "implausible_angle",
    "to_radians",
]

ARM_DOFS_RIGHT: tuple[str, ...] = (
    "right_shoulder_flexion",
    "right_shoulder_abduction",
    "right_shoulder_rotation",
    "right_elbow_flexion",
)
"""Canonical names of the paper's four right-arm DOFs, in the paper's order."""

ARM_DOFS_LEFT: tuple[str, ...] = tuple(name.replace("right_", "left_", 1) for name in ARM_DOFS_RIGHT)
"""Canonical names of the four left-arm DOFs."""

MIN_SAMPLES = 10
"""Default minimum number of samples (fewer cannot carry a differentiable, segmentable movement)."""

GAP_FACTOR = 1.5
"""A time step larger than GAP_FACTOR x the median step is a gap (lost frames)."""

MAX_PLAUSIBLE_RAD = 7.0
"""Largest |angle| [rad] accepted from a source declared in radians (2*pi plus margin; 7 rad = 401 deg)."""

WRAP_JUMP_RAD = np.pi
"""A jump larger than this between consecutive samples is an angle wrap (numpy.unwrap's discontinuity)."""

RESIDUAL_JUMP_RAD = np.pi / 2
"""A jump still larger than this after unwrapping is reported in the notes (e.g. an Euler-angle flip)."""

SPIKE_SPEED_RAD_S = float(np.deg2rad(2000.0))
"""A step between consecutive samples faster than this (2000 deg/s, beyond human joint speeds) that is not a
wrap is reported (warning + note) and left as recorded: it is a glitch of the source, not something to guess."""

_UNITS = ("rad", "deg")


class RecordingError(ValueError):
    """A recording (array, file or dataset entry) that cannot be used; the message says where and what to do."""


class MissingJointsError(RecordingError):
    """Columns asked for by name that the recording or file does not have (the message lists what it has)."""


class RecordingWarning(UserWarning):
    """Something in a recording was repaired (e.g. an angle wrap unwrapped); the repair is kept in ``notes``."""


def format_ranges(indices: Iterable[int], *, offset: int = 0, limit: int = 6) -> str:
    """Format sorted integer indices as compact ranges, e.g. ``"40-51, 60"``.

    Parameters
    ----------
    indices : iterable of int
        Indices (0-based), in increasing order.
    offset : int
        Added to every index (e.g. to turn sample indices into file line numbers).
    limit : int
        At most this many ranges are listed; the rest are summarised as "... (k more)".
    """
    idx = [int(i) + offset for i in indices]
    if not idx:
        return ""
    ranges: list[tuple[int, int]] = []
    start = prev = idx[0]
    for i in idx[1:]:
        if i == prev + 1:
            prev = i
            continue
        ranges.append((start, prev))
        start = prev = i
    ranges.append((start, prev))
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in ranges[:limit]]
    if len(ranges) > limit:
        parts.append(f"... ({len(ranges) - limit} more)")
    return ", ".join(parts)


def implausible_angle(value_rad: float, *, span: bool = False) -> str | None:
    """Why ``value_rad`` cannot be a joint angle (or, with ``span``, a range of motion) in radians, or None.

    The rule every input declared in radians follows (recordings, goals, starts): finite, and abs(value) at most
    :data:`MAX_PLAUSIBLE_RAD`; the message gives the limit and the value read as degrees, for the unit hint.
    """
    v = float(value_rad)
    if not math.isfinite(v):
        return f"{v!r} is not a finite angle"
    if abs(v) > MAX_PLAUSIBLE_RAD:
        what = "moves by" if span else "is"
        hint = (f"; if it is in degrees, that is {math.radians(v):.4g} rad"
                if not span and abs(math.radians(v)) <= MAX_PLAUSIBLE_RAD else "")
        return f"{what} {v:.4g} rad, which no joint can (limit {MAX_PLAUSIBLE_RAD} rad){hint}"
    return None


def to_radians(values: np.ndarray, unit: str, *, where: str, column_names: Sequence[str] | None = None) -> np.ndarray:
    """Convert angles from a declared unit to radians, refusing a unit that cannot be right.

    Parameters
    ----------
    values : ndarray, shape (n_samples, n_dofs)
        Angles in ``unit``.
    unit : {'rad', 'deg'}
        The declared unit.
    where : str
        File path or description, for the error message.
    column_names : sequence of str, optional
        Column names, for the error message.

    Returns
    -------
    ndarray, shape (n_samples, n_dofs)
        Angles [rad] (a new array).

    Raises
    ------
    RecordingError
        If ``unit`` is unknown, or ``unit='rad'`` while a column's first |value| or its range exceeds
        :data:`MAX_PLAUSIBLE_RAD`.
    """
    if unit not in _UNITS:
        raise RecordingError(f"{where}: unknown angle unit {unit!r}; expected 'rad' or 'deg'")
    arr = np.array(values, dtype=float, copy=True)
    if unit == "deg":
        return np.deg2rad(arr)
    if arr.size:
        cols = arr if arr.ndim == 2 else arr.reshape(-1, 1)
        for j in range(cols.shape[1]):
            col = cols[np.isfinite(cols[:, j]), j]
            if not col.size:
                continue
            first, span = abs(float(col[0])), float(np.ptp(col))
            if first > MAX_PLAUSIBLE_RAD or span > MAX_PLAUSIBLE_RAD:
                name = column_names[j] if column_names is not None and j < len(column_names) else f"#{j}"
                what = f"starts at |value| = {first:.4g}" if first > MAX_PLAUSIBLE_RAD else f"spans {span:.4g}"
                raise RecordingError(
                    f"{where}: column {name!r} {what}, which cannot be an angle in radians "
                    f"(limit {MAX_PLAUSIBLE_RAD} rad); the data look like degrees: pass unit='deg' (--unit deg)"
                )
    return arr


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, kw_only=True, eq=False)
class Recording:
    """A validated, immutable multi-joint angle trajectory.

    Parameters
    ----------
    time_s : ndarray, shape (n_samples,)
        Sample times [s], strictly increasing, without gaps (no step > GAP_FACTOR x median step).
    joint_names : tuple of str, length n_dofs
        Unique column names (canonical names such as ``right_elbow_flexion`` where known).
    angles_rad : ndarray, shape (n_samples, n_dofs)
        Joint angles [rad], finite. Wraps (> pi between consecutive samples) are unwrapped on construction.
    source : str
        File path or description of where the data came from (provenance).
    notes : tuple of str
        Repairs and transformations applied (unwraps, resampling, selection); appended to, never rewritten.
    info : object, optional
        Dataset metadata (e.g. :class:`tfs.datasets.UeAdlInfo`); not part of equality or of :meth:`sha256`.
    min_samples : int
        Minimum number of samples accepted (default :data:`MIN_SAMPLES`).

    Notes
    -----
    Two recordings are equal (``==``) when times, names and angles are identical; source, notes and info are
    provenance, not data. Arrays are stored as read-only copies.
    """

    time_s: np.ndarray
    joint_names: tuple[str, ...]
    angles_rad: np.ndarray
    source: str = "<array>"
    notes: tuple[str, ...] = ()
    info: Any = field(default=None, repr=False)
    min_samples: int = field(default=MIN_SAMPLES, repr=False)

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(src, str):
            raise RecordingError(f"source must be a str (file path or description), got {type(src).__name__}")
        if isinstance(self.min_samples, bool) or not isinstance(self.min_samples, (int, np.integer)) or self.min_samples < 2:
            raise RecordingError(f"{src}: min_samples must be an int >= 2, got {self.min_samples!r}")
        names = self.joint_names
        if isinstance(names, str) or not isinstance(names, Sequence):
            raise RecordingError(f"{src}: joint_names must be a sequence of str, got {names!r}")
        names = tuple(names)
        for i, name in enumerate(names):
            if not isinstance(name, str) or not name.strip():
                raise RecordingError(f"{src}: joint name #{i} is {name!r}; names must be non-empty strings")
        seen: dict[str, int] = {}
        dups = []
        for i, name in enumerate(names):
            if name in seen:
                dups.append(f"{name!r} (columns {seen[name]} and {i})")
            else:
                seen[name] = i
        if dups:
            raise RecordingError(f"{src}: duplicate joint names: {', '.join(dups)}; every column needs its own name")

        try:
            t = np.array(self.time_s, dtype=float, copy=True)
            q = np.array(self.angles_rad, dtype=float, copy=True)
        except (TypeError, ValueError) as exc:
            raise RecordingError(f"{src}: time_s and angles_rad must be numeric arrays ({exc})") from None
        if t.ndim != 1:
            raise RecordingError(f"{src}: time_s must have shape (n_samples,), got shape {t.shape}")
        if q.ndim != 2:
            raise RecordingError(f"{src}: angles_rad must have shape (n_samples, n_dofs), got shape {q.shape}")
        if q.shape[0] != t.shape[0]:
            raise RecordingError(
                f"{src}: time_s has {t.shape[0]} samples but angles_rad has {q.shape[0]} rows; they must agree"
            )
        if q.shape[1] != len(names):
            raise RecordingError(
                f"{src}: angles_rad has {q.shape[1]} columns but {len(names)} joint names were given ({names!r})"
            )
        if q.shape[1] == 0:
            raise RecordingError(f"{src}: a recording needs at least one joint column")
        n = t.shape[0]
        if n < self.min_samples:
            raise RecordingError(
                f"{src}: only {n} samples; at least {self.min_samples} are needed (min_samples={self.min_samples})"
            )

        bad_t = np.flatnonzero(~np.isfinite(t))
        if bad_t.size:
            raise RecordingError(f"{src}: time_s has {bad_t.size} non-finite values (samples {format_ranges(bad_t)})")
        for j, name in enumerate(names):
            bad = np.flatnonzero(~np.isfinite(q[:, j]))
            if bad.size:
                kinds = "NaN" if np.isnan(q[bad, j]).all() else "NaN/inf"
                raise RecordingError(
                    f"{src}: column {name!r} has {bad.size} {kinds} samples (samples {format_ranges(bad)}); "
                    "fill or cut them before building a Recording"
                )

        dt = np.diff(t)
        nonpos = np.flatnonzero(dt <= 0)
        if nonpos.size:
            dup = nonpos[dt[nonpos] == 0]
            back = nonpos[dt[nonpos] < 0]
            parts = []
            if dup.size:
                parts.append(f"duplicate time stamps at samples {format_ranges(dup + 1)} (t = {t[dup[0]]:.6g} s, ...)")
            if back.size:
                parts.append(
                    f"time goes backwards at samples {format_ranges(back + 1)} "
                    f"(t = {t[back[0]]:.6g} s then {t[back[0] + 1]:.6g} s)"
                )
            raise RecordingError(f"{src}: time_s must be strictly increasing: {'; '.join(parts)}")
        median_dt = float(np.median(dt))
        gaps = np.flatnonzero(dt > GAP_FACTOR * median_dt)
        if gaps.size:
            first = gaps[0]
            listed = ", ".join(
                f"samples {g}-{g + 1} (t = {t[g]:.6g} s to {t[g + 1]:.6g} s, {dt[g] / median_dt:.1f}x)" for g in gaps[:5]
            )
            more = f", ... ({gaps.size - 5} more)" if gaps.size > 5 else ""
            raise RecordingError(
                f"{src}: {gaps.size} gap(s) in time_s (step > {GAP_FACTOR}x the median step {median_dt:.6g} s): "
                f"{listed}{more}; fill them (interpolate) or split the recording at sample {first + 1}"
            )

        notes = list(self.notes) if not isinstance(self.notes, str) else [self.notes]
        jumps = np.abs(np.diff(q, axis=0))
        wrap_cols = np.flatnonzero((jumps > WRAP_JUMP_RAD).any(axis=0))
        if wrap_cols.size:
            q_unwrapped = np.unwrap(q, discont=WRAP_JUMP_RAD, axis=0)
            for j in wrap_cols:
                where_wraps = np.flatnonzero(jumps[:, j] > WRAP_JUMP_RAD)
                msg = (
                    f"{src}: column {names[j]!r}: unwrapped {where_wraps.size} angle wrap(s) "
                    f"(jump > 180 deg between samples {format_ranges(where_wraps, limit=4)} and the next)"
                )
                residual = np.flatnonzero(np.abs(np.diff(q_unwrapped[:, j])) > RESIDUAL_JUMP_RAD)
                if residual.size:
                    msg += (
                        f"; {residual.size} jump(s) > 90 deg remain after unwrapping "
                        f"(samples {format_ranges(residual, limit=4)})"
                    )
                warnings.warn(msg, RecordingWarning, stacklevel=3)
                notes.append(msg)
            q = q_unwrapped
        if n >= 2:
            speed = np.abs(np.diff(q, axis=0)) / dt[:, None]
            for j in np.flatnonzero((speed > SPIKE_SPEED_RAD_S).any(axis=0)):
                where_spikes = np.flatnonzero(speed[:, j] > SPIKE_SPEED_RAD_S)
                k = int(where_spikes[np.argmax(speed[where_spikes, j])])
                msg = (
                    f"{src}: column {names[j]!r}: {where_spikes.size} step(s) faster than "
                    f"{np.rad2deg(SPIKE_SPEED_RAD_S):.0f} deg/s (largest {np.rad2deg(q[k + 1, j] - q[k, j]):+.1f} deg "
                    f"between samples {k} and {k + 1}; at samples {format_ranges(where_spikes, limit=4)}); "
                    "left as recorded"
                )
                if not any(msg == x for x in notes):
                    warnings.warn(msg, RecordingWarning, stacklevel=3)
                    notes.append(msg)

        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "time_s", _readonly(t))
        object.__setattr__(self, "angles_rad", _readonly(q))
        object.__setattr__(self, "notes", tuple(str(x) for x in notes))
        object.__setattr__(self, "min_samples", int(self.min_samples))

    # --- constructors -------------------------------------------------------------------------------------------
    @classmethod
    def from_array(
        cls,
        angles: np.ndarray,
        *,
        joint_names: Sequence[str],
        rate_hz: float | None = None,
        time_s: np.ndarray | None = None,
        unit: str = "rad",
        source: str = "<array>",
        t0_s: float = 0.0,
        notes: Sequence[str] = (),
        info: Any = None,
        min_samples: int = MIN_SAMPLES,
    ) -> Recording:
        """Build a Recording from an angle array in a declared unit.

        Parameters
        ----------
        angles : array_like, shape (n_samples, n_dofs) or (n_samples,) for a single DOF
            Joint angles in ``unit``.
        joint_names : sequence of str, length n_dofs
            Column names.
        rate_hz : float, optional
            Sampling rate [Hz]; times are ``t0_s + k / rate_hz``. Give exactly one of ``rate_hz``, ``time_s``.
        time_s : array_like, shape (n_samples,), optional
            Sample times [s].
        unit : {'rad', 'deg'}
            Unit of ``angles``; 'rad' with a first |value| or a range > 7 is refused (the data are probably degrees).
        source : str
            File path or description.
        t0_s : float
            Time of the first sample [s] when ``rate_hz`` is given.
        notes, info, min_samples
            As in :class:`Recording`.

        Returns
        -------
        Recording

        Raises
        ------
        RecordingError
            On any inconsistency (see :class:`Recording`).
        """
        names = tuple(joint_names) if not isinstance(joint_names, str) else (joint_names,)
        try:
            arr = np.asarray(angles, dtype=float)
        except (TypeError, ValueError) as exc:
            raise RecordingError(f"{source}: angles must be a numeric array ({exc})") from None
        if arr.ndim == 1 and len(names) == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise RecordingError(f"{source}: angles must have shape (n_samples, n_dofs), got shape {arr.shape}")
        q = to_radians(arr, unit, where=source, column_names=names)
        if (rate_hz is None) == (time_s is None):
            raise RecordingError(f"{source}: give exactly one of rate_hz and time_s (got {'both' if rate_hz else 'neither'})")
        if rate_hz is not None:
            if not np.isfinite(rate_hz) or rate_hz <= 0:
                raise RecordingError(f"{source}: rate_hz must be a positive finite number, got {rate_hz!r}")
            t = t0_s + np.arange(q.shape[0], dtype=float) / float(rate_hz)
        else:
            t = np.asarray(time_s, dtype=float)
        return cls(
            time_s=t,
            joint_names=names,
            angles_rad=q,
            source=source,
            notes=tuple(notes),
            info=info,
            min_samples=min_samples,
        )

    # --- derived quantities -------------------------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.time_s.shape[0])

    @property
    def n_dofs(self) -> int:
        """Number of joint columns."""
        return len(self.joint_names)

    @property
    def rate_hz(self) -> float:
        """Sampling rate [Hz]: 1 / median time step."""
        return float(1.0 / np.median(np.diff(self.time_s)))

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def angles_deg(self) -> np.ndarray:
        """Joint angles [deg], shape (n_samples, n_dofs) (a new array)."""
        return np.rad2deg(self.angles_rad)

    def column(self, name: str) -> np.ndarray:
        """Angles [rad] of one joint, shape (n_samples,) (read-only view)."""
        return self.angles_rad[:, self._index(name)]

    def _index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise RecordingError(
                f"{self.source}: no joint named {name!r}; available: {', '.join(self.joint_names)}"
            ) from None

    # --- transformations ----------------------------------------------------------------------------------------
    def select(self, joint_names: Sequence[str]) -> Recording:
        """A new Recording with the named columns, in the given order.

        Parameters
        ----------
        joint_names : sequence of str
            Names to keep (each at most once).

        Raises
        ------
        RecordingError
            If a name is repeated; :class:`MissingJointsError` if one is unknown (the message lists the
            available names).
        """
        names = (joint_names,) if isinstance(joint_names, str) else tuple(joint_names)
        unknown = [n for n in names if n not in self.joint_names]
        if unknown:
            raise MissingJointsError(
                f"{self.source}: unknown joint name(s) {', '.join(map(repr, unknown))}; "
                f"available: {', '.join(self.joint_names)}"
            )
        if not names:
            raise RecordingError(f"{self.source}: select() needs at least one joint name")
        idx = [self.joint_names.index(n) for n in names]
        return replace(self, joint_names=names, angles_rad=self.angles_rad[:, idx])

    def resample(self, rate_hz: float, *, method: str = "cubic") -> Recording:
        """Interpolate onto a uniform time grid.

        The grid is ``t0 + k / rate_hz`` for k = 0, 1, ... while it stays within [t0, t_end] (t_end itself is
        included when it falls on the grid within 1e-9 of a step). ``method='cubic'`` uses a not-a-knot cubic
        spline through the samples (scipy.interpolate.CubicSpline; C2, exact for cubic trajectories);
        ``method='linear'`` joins samples by straight lines (never overshoots, C0 only).

        Parameters
        ----------
        rate_hz : float
            New sampling rate [Hz], positive.
        method : {'cubic', 'linear'}
            Interpolation scheme.

        Returns
        -------
        Recording
            Same names, source and info; a note records the resampling.
        """
        if not np.isfinite(rate_hz) or rate_hz <= 0:
            raise RecordingError(f"{self.source}: rate_hz must be a positive finite number, got {rate_hz!r}")
        if method not in ("cubic", "linear"):
            raise RecordingError(f"{self.source}: unknown resampling method {method!r}; expected 'cubic' or 'linear'")
        t0 = float(self.time_s[0])
        n_new = int(np.floor(self.duration_s * rate_hz + 1e-9)) + 1
        t_new = t0 + np.arange(n_new, dtype=float) / float(rate_hz)
        t_new = np.minimum(t_new, self.time_s[-1])  # guard against round-off past the last sample
        if method == "cubic":
            from scipy.interpolate import CubicSpline

            q_new = CubicSpline(self.time_s, self.angles_rad, axis=0, bc_type="not-a-knot")(t_new)
        else:
            q_new = np.column_stack([np.interp(t_new, self.time_s, self.angles_rad[:, j]) for j in range(self.n_dofs)])
        note = f"resampled from {self.rate_hz:.6g} Hz to {rate_hz:.6g} Hz ({method})"
        return replace(
            self,
            time_s=t_new,
            angles_rad=q_new,
            notes=(*self.notes, note),
        )

    # --- provenance ---------------------------------------------------------------------------------------------
    def sha256(self) -> str:
        """SHA-256 (hex) of the data: joint names, time_s and angles_rad as little-endian float64 bytes.

        Source, notes and info are not included: two recordings with the same data have the same digest.
        """
        h = hashlib.sha256()
        h.update("\x1f".join(self.joint_names).encode("utf-8"))
        h.update(b"\x00")
        h.update(np.ascontiguousarray(self.time_s, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.angles_rad, dtype="<f8").tobytes())
        return h.hexdigest()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Recording):
            return NotImplemented
        return (
            self.joint_names == other.joint_names
            and np.array_equal(self.time_s, other.time_s)
            and np.array_equal(self.angles_rad, other.angles_rad)
        )

    def __hash__(self) -> int:
        return hash(self.sha256())

    def __repr__(self) -> str:
        return (
            f"Recording(source={self.source!r}, n_samples={self.n_samples}, rate_hz={self.rate_hz:.6g}, "
            f"duration_s={self.duration_s:.6g}, joint_names={self.joint_names!r}, notes={len(self.notes)})"
        )
