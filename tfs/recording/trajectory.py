"""The :class:`Recording` value: sample times [s], joint names and joint angles [rad], plus where it came from.

A Recording is immutable, and construction validates everything later stages rely on
(:mod:`tfs.recording.validation`), so a Recording that exists is usable.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from .angles import to_radians
from .errors import MissingJointsError, RecordingError
from .validation import (
    MIN_SAMPLES,
    check_names,
    check_samples,
    check_time_steps,
    report_spikes,
    unwrap_angles,
)

__all__ = ["Recording"]


def _readonly(arr: np.ndarray) -> np.ndarray:
    """``arr`` made read-only, in place."""
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, kw_only=True, eq=False)
class Recording:
    """A validated, immutable multi-joint angle trajectory.

    Parameters
    ----------
    time_s : ndarray, shape (n_samples,)
        Sample times [s], strictly increasing, without gaps (no step > :data:`~tfs.recording.validation.GAP_FACTOR` x median step).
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
        names = check_names(self.joint_names, src)
        samples = check_samples(self.time_s, self.angles_rad, names, src, self.min_samples)
        t = samples.time_s
        check_time_steps(t, src)
        notes = tuple(self.notes) if not isinstance(self.notes, str) else (self.notes,)
        unwrapped = unwrap_angles(samples.angles_rad, names, src, notes)
        q = unwrapped.angles_rad
        notes = report_spikes(q, t, names, src, unwrapped.notes)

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
        notes : sequence of str
            As in :class:`Recording`.
        info : object, optional
            As in :class:`Recording`.
        min_samples : int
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
        """Angles [rad] of one joint.

        Parameters
        ----------
        name : str
            The joint.

        Returns
        -------
        ndarray, shape (n_samples,)
            A read-only view.

        Raises
        ------
        RecordingError
            No joint of that name.
        """
        return self.angles_rad[:, self._index(name)]

    def _index(self, name: str) -> int:
        """Column of joint ``name``, or :class:`RecordingError` listing the joints."""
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

        Returns
        -------
        Recording
            Same times, source, notes and info.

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
