"""The checks and repairs every :class:`~tfs.recording.Recording` passes on construction.

- shapes agree (``time_s`` is (n_samples,), ``angles_rad`` is (n_samples, n_dofs), one name per column);
- no NaN/inf samples (the error names the column and the sample ranges);
- time stamps strictly increasing, without gaps (a step larger than :data:`GAP_FACTOR` times the median step);
- joint names unique and non-empty; at least ``min_samples`` samples (default :data:`MIN_SAMPLES`);
- angle wraps (a jump of more than :math:`\\pi` rad, 180 deg, between consecutive samples, as Euler angles
  produce at +-180 deg) are unwrapped with :func:`numpy.unwrap`; each unwrap is reported with a
  :class:`~tfs.recording.RecordingWarning` and kept in the notes;
- steps faster than :data:`SPIKE_SPEED_RAD_S` are reported the same way and left as recorded.

Sample indices in messages are 0-based positions in the arrays ("samples 40-51"); file readers translate them
into file lines.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import RecordingError, RecordingWarning, format_ranges

__all__ = ["MIN_SAMPLES", "GAP_FACTOR", "WRAP_JUMP_RAD", "RESIDUAL_JUMP_RAD", "SPIKE_SPEED_RAD_S", "Samples",
           "Repaired", "check_names", "check_samples", "check_time_steps", "unwrap_angles", "report_spikes"]

MIN_SAMPLES = 10
"""Default minimum number of samples (fewer cannot carry a differentiable, segmentable movement)."""

GAP_FACTOR = 1.5
"""A time step larger than GAP_FACTOR x the median step is a gap (lost frames)."""

WRAP_JUMP_RAD = np.pi
"""A jump larger than this between consecutive samples is an angle wrap (numpy.unwrap's discontinuity)."""

RESIDUAL_JUMP_RAD = np.pi / 2
"""A jump still larger than this after unwrapping is reported in the notes (e.g. an Euler-angle flip)."""

SPIKE_SPEED_RAD_S = float(np.deg2rad(2000.0))
"""A step between consecutive samples faster than this (2000 deg/s, beyond human joint speeds) that is not a
wrap is reported (warning + note) and left as recorded: it is a glitch of the source, not something to guess."""

_WARN_STACKLEVEL = 4
"""Warnings of the repairs point at the code that built the Recording (this module, ``__post_init__``, the
dataclass ``__init__``, then the caller)."""


@dataclass(frozen=True, kw_only=True, eq=False)
class Samples:
    """Sample times and angles as float arrays of agreeing shapes (:func:`check_samples`).

    Parameters
    ----------
    time_s : ndarray, shape (n_samples,)
        Sample times [s] (a new array).
    angles_rad : ndarray, shape (n_samples, n_dofs)
        Angles [rad] (a new array).
    """

    time_s: np.ndarray
    angles_rad: np.ndarray


@dataclass(frozen=True, kw_only=True, eq=False)
class Repaired:
    """Angles after a repair and the notes that say what was done (:func:`unwrap_angles`).

    Parameters
    ----------
    angles_rad : ndarray, shape (n_samples, n_dofs)
        The angles, repaired.
    notes : tuple of str
        The notes before the repair, then one per repaired column.
    """

    angles_rad: np.ndarray
    notes: tuple


def check_names(names, src: str) -> tuple[str, ...]:
    """Joint names as a tuple of unique non-empty strings.

    Parameters
    ----------
    names : sequence of str
        One per column.
    src : str
        Names the recording in error messages.

    Returns
    -------
    tuple of str

    Raises
    ------
    RecordingError
        Not a sequence of strings, an empty name, or a name given twice.
    """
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
    return names


def check_samples(time_s, angles_rad, names: tuple[str, ...], src: str, min_samples: int) -> Samples:
    """Times and angles as float arrays of agreeing shapes, enough samples, all finite.

    Parameters
    ----------
    time_s : array_like, shape (n_samples,)
        Sample times [s].
    angles_rad : array_like, shape (n_samples, n_dofs)
        Angles [rad].
    names : tuple of str
        One per column (:func:`check_names`).
    src : str
        Names the recording in error messages.
    min_samples : int
        Fewest samples accepted.

    Returns
    -------
    Samples
        Copies as float arrays.

    Raises
    ------
    RecordingError
        Non-numeric data, shapes that do not agree, too few samples, or non-finite values (named by column and
        sample ranges).
    """
    try:
        t = np.array(time_s, dtype=float, copy=True)
        q = np.array(angles_rad, dtype=float, copy=True)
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
    if n < min_samples:
        raise RecordingError(
            f"{src}: only {n} samples; at least {min_samples} are needed (min_samples={min_samples})"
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
    return Samples(time_s=t, angles_rad=q)


def check_time_steps(t: np.ndarray, src: str) -> None:
    """Refuse time stamps that are not strictly increasing or that have gaps (module docstring).

    Parameters
    ----------
    t : ndarray, shape (n_samples,)
        Finite sample times [s].
    src : str
        Names the recording in error messages.

    Raises
    ------
    RecordingError
        Duplicate or decreasing stamps, or steps larger than :data:`GAP_FACTOR` times the median step (the
        message lists the first five gaps and where to split).
    """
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


def unwrap_angles(q: np.ndarray, names: tuple[str, ...], src: str, notes: tuple) -> Repaired:
    """Unwrap every column that jumps by more than :data:`WRAP_JUMP_RAD`, with a warning and a note per column.

    Parameters
    ----------
    q : ndarray, shape (n_samples, n_dofs)
        Finite angles [rad].
    names : tuple of str
        Column names, for the messages.
    src : str
        Names the recording in the messages.
    notes : tuple of str
        The recording's notes so far.

    Returns
    -------
    Repaired
        ``q`` itself when nothing wraps; the note also names jumps above :data:`RESIDUAL_JUMP_RAD` that remain.
    """
    notes = list(notes)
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
            warnings.warn(msg, RecordingWarning, stacklevel=_WARN_STACKLEVEL)
            notes.append(msg)
        q = q_unwrapped
    return Repaired(angles_rad=q, notes=tuple(notes))


def report_spikes(q: np.ndarray, t: np.ndarray, names: tuple[str, ...], src: str, notes: tuple) -> tuple:
    """Report steps faster than :data:`SPIKE_SPEED_RAD_S` (warning and note per column), leaving them as recorded.

    Parameters
    ----------
    q : ndarray, shape (n_samples, n_dofs)
        Angles [rad], unwrapped.
    t : ndarray, shape (n_samples,)
        Sample times [s], strictly increasing.
    names : tuple of str
        Column names, for the messages.
    src : str
        Names the recording in the messages.
    notes : tuple of str
        The notes so far; a note already there (a rebuilt recording) is not reported again.

    Returns
    -------
    tuple of str
        The notes, with one more per column that has fast steps.
    """
    notes = list(notes)
    if t.shape[0] >= 2:
        dt = np.diff(t)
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
                warnings.warn(msg, RecordingWarning, stacklevel=_WARN_STACKLEVEL)
                notes.append(msg)
    return tuple(notes)
