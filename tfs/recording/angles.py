"""Joint angles: the canonical arm DOF names, and the units and magnitudes an angle in radians can have.

The declared unit is checked where it is declared (:meth:`~tfs.recording.Recording.from_array`,
:func:`tfs.io_csv.read_csv`): a column said to be in radians whose first sample exceeds
:data:`MAX_PLAUSIBLE_RAD` in magnitude (7 rad, 401 deg) or whose range exceeds it (more than any anatomical joint
range) is rejected with the advice to pass ``unit='deg'`` (``--unit deg``). The first sample and the range, not
max |value|, are tested so that an unwrapped recording (np.unwrap keeps the first sample and adds multiples of
:math:`2\\pi`) can be written and read back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import RecordingError

__all__ = ["ARM_DOFS_RIGHT", "ARM_DOFS_LEFT", "MAX_PLAUSIBLE_RAD", "implausible_angle", "to_radians"]

ARM_DOFS_RIGHT: tuple[str, ...] = (
    "right_shoulder_flexion",
    "right_shoulder_abduction",
    "right_shoulder_rotation",
    "right_elbow_flexion",
)
"""Canonical names of the paper's four right-arm DOFs, in the paper's order."""

ARM_DOFS_LEFT: tuple[str, ...] = tuple(name.replace("right_", "left_", 1) for name in ARM_DOFS_RIGHT)
"""Canonical names of the four left-arm DOFs."""

MAX_PLAUSIBLE_RAD = 7.0
"""Largest |angle| [rad] accepted from a source declared in radians (2*pi plus margin; 7 rad = 401 deg)."""

_UNITS = ("rad", "deg")
"""The angle units a source may declare."""


def implausible_angle(value_rad: float, *, span: bool = False) -> str | None:
    """Why ``value_rad`` cannot be a joint angle (or, with ``span``, a range of motion) in radians, or None.

    The rule every input declared in radians follows (recordings, goals, starts): finite, and abs(value) at most
    :data:`MAX_PLAUSIBLE_RAD`.

    Parameters
    ----------
    value_rad : float
        The angle (or range) [rad].
    span : bool
        ``value_rad`` is a range of motion, not an angle (the message says "moves by").

    Returns
    -------
    str or None
        The reason, with the limit and the value read as degrees (a unit hint); None for a plausible angle.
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
