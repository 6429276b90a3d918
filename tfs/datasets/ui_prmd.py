"""UI-PRMD: University of Idaho Physical Rehabilitation Movement Data (Vakanski et al., Data 2018, PDDL 1.0).

Files ``mMM_sSS_eEE_angles[_inc].txt[.gz]``: comma-separated, no header, one row per frame, Euler angles in
degrees. ``_inc`` (or an ``Incorrect Segmented Movements`` folder) marks the deliberately incorrect executions.
The sensor is told by the column count:

- Vicon, 100 Hz, 117 columns = 39 joints x (Y, X, Z). Right shoulder = joint 28 -> columns 84, 85, 86;
  right elbow = joint 30 -> column 90 (only its first component moves). Left: shoulder = joint 27 -> columns
  81, 82, 83; elbow = joint 29 -> column 87. Any other column loads by its ``<joint>.<axis>`` name
  (``joints=``): :data:`UI_PRMD_TRAINER_JOINTS` adds the thorax (joint 7, columns 21-23, ``thorax.Y``,
  ``thorax.X``, ``thorax.Z``) to the arm, for the Virtual Trainer (:mod:`tfs.trainer`).

  ===========  ==========================  ====  ========================================
  column       canonical name              sign  meaning
  ===========  ==========================  ====  ========================================
  84 (Y)       right_shoulder_flexion      +1    ~ flexion-extension (dataset README)
  85 (X)       right_shoulder_abduction    +1    ~ abduction-adduction
  86 (Z)       right_shoulder_rotation     +1    ~ rotation
  90 (Y)       right_elbow_flexion         +1    elbow, first component
  ===========  ==========================  ====  ========================================

- Kinect, 30 Hz, 66 columns = 22 joints x 3, in the data descriptor's skeleton order
  (:data:`UI_PRMD_KINECT_JOINTS`; recalled and checked against the data, ``docs/measurements/datasets.md``).
  Right shoulder = joint 11 -> columns 33, 34, 35, right elbow = joint 12 -> column 36 (left: joints 7, 8 ->
  columns 21-23 and 24). Sign +1; the component order is assumed to match Vicon's (Y, X, Z).

The defects of the real files these loaders handle (wrapped Euler angles, dropouts coded as zeros, a
single-frame file) are listed in ``docs/measurements/datasets.md``.
"""

from __future__ import annotations

import io
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..files import InputFileError, read_text
from ..recording import (
    ARM_DOFS_LEFT,
    ARM_DOFS_RIGHT,
    MissingJointsError,
    Recording,
    RecordingError,
    RecordingWarning,
    format_ranges,
)
from .common import canonical_arm, check_side

__all__ = [
    "UI_PRMD_VICON_RATE_HZ",
    "UI_PRMD_KINECT_RATE_HZ",
    "UI_PRMD_VICON_COLUMNS",
    "UI_PRMD_KINECT_COLUMNS",
    "UI_PRMD_THORAX",
    "UI_PRMD_TRAINER_JOINTS",
    "UI_PRMD_MOVEMENTS",
    "UI_PRMD_NAME",
    "UI_PRMD_VICON_JOINTS",
    "UI_PRMD_KINECT_JOINTS",
    "UiPrmdInfo",
    "load_ui_prmd",
]

UI_PRMD_VICON_RATE_HZ = 100.0
"""Sampling rate of the Vicon files [Hz]."""

UI_PRMD_KINECT_RATE_HZ = 30.0
"""Sampling rate of the Kinect files [Hz]."""

UI_PRMD_VICON_COLUMNS: dict[str, tuple[int, int, int, int]] = {"R": (84, 85, 86, 90), "L": (81, 82, 83, 87)}
"""Side to the 0-based Vicon columns of (shoulder_flexion, shoulder_abduction, shoulder_rotation, elbow_flexion)."""

UI_PRMD_KINECT_COLUMNS: dict[str, tuple[int, int, int, int]] = {"R": (33, 34, 35, 36), "L": (21, 22, 23, 24)}
"""Side to the 0-based Kinect columns of the same four DOFs."""

UI_PRMD_THORAX: tuple[str, str, str] = ("thorax.Y", "thorax.X", "thorax.Z")
"""The Vicon thorax angles (joint 7, columns 21-23), as recorded: the trunk posture that a shoulder exercise is
done wrong with (leaning, twisting). Their anatomical axes are not documented by the dataset."""
UI_PRMD_TRAINER_JOINTS: dict[str, tuple[str, ...]] = {
    "R": ARM_DOFS_RIGHT + UI_PRMD_THORAX, "L": ARM_DOFS_LEFT + UI_PRMD_THORAX}
"""The joints of a Virtual Trainer reference of a UI-PRMD Vicon shoulder exercise: the four arm DOFs and the
thorax (:mod:`tfs.trainer`: with the thorax, correct and incorrect executions separate better in every exercise)."""

_VICON_NCOLS = 117
_KINECT_NCOLS = 66

UI_PRMD_MOVEMENTS = {
    "m01": "deep squat",
    "m02": "hurdle step",
    "m03": "inline lunge",
    "m04": "side lunge",
    "m05": "sit to stand",
    "m06": "standing active straight leg raise",
    "m07": "standing shoulder abduction",
    "m08": "standing shoulder extension",
    "m09": "standing shoulder internal-external rotation",
    "m10": "standing shoulder scaption",
}
"""Movement code of the file name to the exercise in words."""

UI_PRMD_NAME = re.compile(r"^(m\d{2})_(s\d{2})_e(\d{2})_angles(_inc)?\.txt(\.gz)?$", re.IGNORECASE)
"""A UI-PRMD file name: movement, subject, episode, incorrect marker, compression."""


@dataclass(frozen=True, kw_only=True)
class UiPrmdInfo:
    """Metadata of a UI-PRMD episode, parsed from ``mMM_sSS_eEE_angles[_inc].txt.gz`` and its folder.

    Attributes
    ----------
    movement : str
        e.g. ``'m07'``; ``movement_name`` says it in words.
    subject : str
        e.g. ``'s01'``.
    episode : int
        Repetition number (1-10).
    correct : bool
        False for the deliberately incorrect executions (``_inc`` suffix or ``Incorrect ...`` folder).
    sensor : str
        ``'vicon'`` (117 columns, 100 Hz) or ``'kinect'`` (66 columns, 30 Hz).
    side : str
        The arm loaded, ``'R'`` or ``'L'``.
    dataset : str
        ``'ui-prmd'``.
    """

    movement: str | None
    movement_name: str | None
    subject: str | None
    episode: int | None
    correct: bool
    sensor: str
    side: str
    dataset: str = "ui-prmd"


UI_PRMD_VICON_JOINTS: tuple[str, ...] = (
    "head", "left_head", "right_head", "left_neck", "right_neck", "left_clavicle", "right_clavicle", "thorax",
    "left_thorax", "right_thorax", "pelvis", "left_pelvis", "right_pelvis", "left_hip", "right_hip", "left_femur",
    "right_femur", "left_knee", "right_knee", "left_tibia", "right_tibia", "left_ankle", "right_ankle",
    "left_foot", "right_foot", "left_toe", "right_toe", "left_shoulder", "right_shoulder", "left_elbow",
    "right_elbow", "left_radius", "right_radius", "left_wrist", "right_wrist", "left_upperhand",
    "right_upperhand", "left_hand", "right_hand",
)  # fmt: skip
"""The 39 Vicon joints in column order (each contributes Y, X, Z)."""

UI_PRMD_KINECT_JOINTS: tuple[str, ...] = (
    "waist", "spine", "chest", "neck", "head", "head_tip", "left_collar", "left_upper_arm", "left_forearm",
    "left_hand", "right_collar", "right_upper_arm", "right_forearm", "right_hand", "left_upper_leg",
    "left_lower_leg", "left_foot", "left_leg_toes", "right_upper_leg", "right_lower_leg", "right_foot",
    "right_leg_toes",
)  # fmt: skip
"""The 22 Kinect joints in column order (inferred; ``docs/measurements/datasets.md``)."""


def _all_column_names(sensor: str) -> tuple[str, ...]:
    """Every column of a ``sensor`` file named ``<joint>.<axis>`` (Vicon Y, X, Z; Kinect c0, c1, c2)."""
    if sensor == "vicon":
        return tuple(f"{j}.{ax}" for j in UI_PRMD_VICON_JOINTS for ax in ("Y", "X", "Z"))
    return tuple(f"{j}.{k}" for j in UI_PRMD_KINECT_JOINTS for k in ("c0", "c1", "c2"))


@dataclass(frozen=True, kw_only=True)
class _Columns:
    """Columns of a UI-PRMD file chosen by name: the names, and their 0-based indices in the file."""

    names: tuple
    indices: list


@dataclass(frozen=True, kw_only=True, eq=False)
class _DropoutRuns:
    """Dropout rows of a UI-PRMD file: the leading and trailing counts, and the interior rows."""

    lead: int
    trail: int
    interior: np.ndarray


def _ui_prmd_columns(p: str, sensor: str, side: str, joints) -> _Columns:
    """Names and 0-based column indices of ``joints`` (canonical arm names of ``side`` or ``<joint>.<axis>``)."""
    wanted = (joints,) if isinstance(joints, str) else tuple(joints)
    if not wanted:
        raise RecordingError(f"{p}: joints is empty; name at least one column (e.g. {canonical_arm(side)[0]!r})")
    if len(set(wanted)) != len(wanted):
        raise RecordingError(f"{p}: joints lists a column twice: {wanted!r}")
    arm_cols = (UI_PRMD_VICON_COLUMNS if sensor == "vicon" else UI_PRMD_KINECT_COLUMNS)[side]
    index = dict(zip(canonical_arm(side), arm_cols))
    index.update({name: j for j, name in enumerate(_all_column_names(sensor))})
    unknown = [n for n in wanted if not isinstance(n, str) or n not in index]
    if unknown:
        example = "thorax.Y" if sensor == "vicon" else "chest.c0"
        raise MissingJointsError(
            f"{p}: no column(s) {', '.join(map(repr, unknown))} in a UI-PRMD {sensor} file; name the arm DOFs "
            f"({', '.join(canonical_arm(side))}) or any column as <joint>.<axis> (e.g. {example!r})"
        )
    return _Columns(names=wanted, indices=[index[n] for n in wanted])


def _dropout_groups(names: Sequence[str], side: str) -> list[list[int]]:
    """Columns that drop out together: the four arm DOFs as one group, every other joint's loaded axes as one."""
    arm = set(canonical_arm(side))
    groups: dict[str, list[int]] = {}
    for j, name in enumerate(names):
        groups.setdefault("arm" if name in arm else name.split(".")[0], []).append(j)
    return list(groups.values())


def _zero_runs(raw: np.ndarray, groups: Sequence[Sequence[int]]) -> _DropoutRuns:
    """Leading and trailing counts of dropout rows, and the interior such rows: rows in which every column of
    some group is exactly 0."""
    zero = np.zeros(raw.shape[0], dtype=bool)
    for g in groups:
        zero |= (raw[:, list(g)] == 0.0).all(axis=1)
    n = zero.size
    lead = int(np.argmin(zero)) if not zero.all() else n
    trail = int(np.argmin(zero[::-1])) if not zero.all() else n
    interior = np.flatnonzero(zero[lead : n - trail]) + lead if lead < n else np.empty(0, dtype=int)
    return _DropoutRuns(lead=lead, trail=trail, interior=interior)


def load_ui_prmd(
    path: str | os.PathLike[str],
    *,
    side: str = "R",
    all_columns: bool = False,
    trim_dropouts: bool = True,
    joints: Sequence[str] | None = None,
) -> Recording:
    """Load the four arm DOFs (or other columns) of a UI-PRMD angle file (Vicon or Kinect, told by the column count).

    Parameters
    ----------
    path : path-like
        ``mMM_sSS_eEE_angles[_inc].txt[.gz]``: comma-separated degrees, no header.
    side : {'R', 'L'}
        Which arm to load (the shoulder exercises m07-m10 are done with the right arm).
    all_columns : bool
        Load all 117 (Vicon) or 66 (Kinect) columns instead of the four arm DOFs, named ``<joint>.<axis>``
        (``right_shoulder.Y``; Kinect ``right_upper_arm.c0``); no dropout trimming then.
    trim_dropouts : bool
        Frames in which the four arm columns are all exactly 0.0 are tracking dropouts (the Vicon export codes
        a lost segment as zeros; found at the start of m10_s02_e01, m10_s05_e02 and m10_s05_e02_inc and at the
        end of m10_s05_e06_inc). With True (default) leading and trailing dropout runs are cut, with a
        :class:`~tfs.recording.RecordingWarning` and a note; interior runs are an error. A file whose arm
        columns are zero throughout (e.g. m10_s05_e01) is kept whole: a recording with no movement. With
        ``joints``, a dropout is a frame in which the arm columns are exactly 0 (the Vicon export zeroes the
        thorax with the arm), and also one in which every loaded column of one other joint is (the thorax alone
        is 0 in the first 9-63 frames of 7 files, e.g. m07_s03_e01, and in the last 3 of m08_s05_e10).
    joints : sequence of str, optional
        The columns to load, in this order: the canonical arm names of ``side`` and/or any column by its
        ``<joint>.<axis>`` name (``thorax.Y``; Kinect ``chest.c0``), e.g. :data:`UI_PRMD_TRAINER_JOINTS`
        (default: the four arm DOFs). Not with ``all_columns``.

    Returns
    -------
    Recording
        Canonical arm DOF names (or ``joints``), ``angles_rad`` shape (n_frames, 4) [rad], unwrapped (with a
        :class:`~tfs.recording.RecordingWarning` per wrapped column), ``info`` a :class:`UiPrmdInfo`.

    Raises
    ------
    RecordingError
        If the file cannot be read as numbers, has neither 117 (Vicon) nor 66 (Kinect) columns, or has no
        column of a name in ``joints``.
    """
    p = str(path)
    the_side = check_side(side, p)
    if joints is not None and all_columns:
        raise RecordingError(f"{p}: pass either joints=[...] or all_columns=True, not both")
    try:
        data = np.loadtxt(io.StringIO(read_text(p, what="UI-PRMD angle file")), delimiter=",", ndmin=2)
    except FileNotFoundError:
        raise RecordingError(f"{p}: file not found") from None
    except InputFileError as exc:
        raise RecordingError(str(exc)) from None
    except (ValueError, OSError, EOFError) as exc:
        raise RecordingError(f"{p}: not a UI-PRMD angle file (comma-separated numbers): {exc}") from None
    ncol = data.shape[1]
    if ncol == _VICON_NCOLS:
        sensor, rate, cols = "vicon", UI_PRMD_VICON_RATE_HZ, UI_PRMD_VICON_COLUMNS[the_side]
    elif ncol == _KINECT_NCOLS:
        sensor, rate, cols = "kinect", UI_PRMD_KINECT_RATE_HZ, UI_PRMD_KINECT_COLUMNS[the_side]
    else:
        raise RecordingError(
            f"{p}: {ncol} columns; a UI-PRMD angle file has {_VICON_NCOLS} (Vicon, 39 joints x 3) "
            f"or {_KINECT_NCOLS} (Kinect, 22 joints x 3)"
        )
    base = os.path.basename(p)
    m = UI_PRMD_NAME.match(base)
    in_incorrect_folder = any(part.lower().startswith("incorrect") for part in Path(p).parts[:-1])
    movement = m.group(1).lower() if m else None
    info = UiPrmdInfo(
        movement=movement,
        movement_name=UI_PRMD_MOVEMENTS.get(movement) if movement else None,
        subject=m.group(2).lower() if m else None,
        episode=int(m.group(3)) if m else None,
        correct=not ((m is not None and m.group(4) is not None) or in_incorrect_folder),
        sensor=sensor,
        side=the_side,
    )
    if all_columns:
        return Recording.from_array(data, joint_names=_all_column_names(sensor), rate_hz=rate, unit="deg", source=p, info=info)
    names = canonical_arm(the_side)
    if joints is not None:
        chosen = _ui_prmd_columns(p, sensor, the_side, joints)
        names, cols = chosen.names, chosen.indices
    raw = data[:, list(cols)]
    notes: list[str] = []
    t0_s = 0.0
    if trim_dropouts:
        runs = _zero_runs(raw, _dropout_groups(names, the_side))
        lead, trail, interior = runs.lead, runs.trail, runs.interior
        n = raw.shape[0]
        if interior.size:
            raise RecordingError(
                f"{p}: the arm columns, or all loaded columns of a joint, are exactly 0 (a tracking dropout) in interior frames "
                f"{format_ranges(interior)}; cut the file there or fill the frames"
            )
        if 0 < lead + trail < n:
            msg = (f"{p}: cut {lead} leading and {trail} trailing dropout frame(s) (the arm columns, or all loaded "
                   "columns of a joint, exactly 0)")
            warnings.warn(msg, RecordingWarning, stacklevel=2)
            notes.append(msg)
            raw = raw[lead : n - trail]
            t0_s = lead / rate
        elif lead == n:
            notes.append(f"{p}: every frame is a dropout (the arm columns, or all loaded columns of a joint, exactly 0): "
                         "no data / no movement")
    return Recording.from_array(
        raw, joint_names=names, rate_hz=rate, unit="deg", source=p, info=info, t0_s=t0_s, notes=notes
    )
