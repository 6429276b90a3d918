"""Loaders for the two public datasets of real arm movements, and the recordings bundled with the package.

Every loader returns a :class:`~tfs.recording.Recording` with canonical DOF names (:data:`ARM_DOFS_RIGHT`,
:data:`ARM_DOFS_LEFT`), angles in radians, and the file's metadata in ``Recording.info``. Values are taken as
recorded: every mapping below has sign +1 (no column is negated); the observed direction of each is stated so
that a robot mapping can fix its own signs.

UE-ADL (upper-limb activities of daily living; GitHub MiaH-kin/UE_ADLdatabase, MIT licence)
-------------------------------------------------------------------------------------------
Files ``ADLnnn<Task><Side><Trial>angles.csv``: one header row, no time column, 100 Hz (Vicon), angles in
degrees; some headers start with a UTF-8 byte-order mark (read with ``utf-8-sig``). Task F = reach forward,
A = reach across, D = drinking, C = comb hair; side L/R; trial 1-5. Columns are found by header name:

====================================  ==========================  ====  ==================================
UE-ADL column                         canonical name              sign  observed direction (+)
====================================  ==========================  ====  ==================================
Shoulder flexion-extension            <side>_shoulder_flexion     +1    flexion (rises in reach forward)
Shoulder horiz abd-adduction          <side>_shoulder_abduction   +1    rises in reach across (horizontal
                                                                        adduction): the column is the
                                                                        horizontal abd-/adduction angle
Shoulder internal-external rotation   <side>_shoulder_rotation    +1    as recorded (humeral rotation)
elbow flexion-extension               <side>_elbow_flexion        +1    flexion (about 80 deg at the start
                                                                        position, near 0 at full reach)
====================================  ==========================  ====  ==================================

The angles are relative to the authors' static calibration pose, so offsets are not anatomical zeros (shoulder
flexion is about -37 deg with the hand on the table).

UI-PRMD (University of Idaho Physical Rehabilitation Movement Data; Vakanski et al., Data 2018, PDDL 1.0)
-------------------------------------------------------------------------------------------------------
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

- Kinect, 30 Hz, 66 columns = 22 joints x 3. Joint order (0-based) as in the data descriptor's Kinect skeleton:
  0 waist, 1 spine, 2 chest, 3 neck, 4 head, 5 head tip, 6 left collar, 7 left upper arm, 8 left forearm,
  9 left hand, 10 right collar, 11 right upper arm, 12 right forearm, 13 right hand, 14 left upper leg,
  15 left lower leg, 16 left foot, 17 left leg toes, 18 right upper leg, 19 right lower leg, 20 right foot,
  21 right leg toes. The descriptor's text could not be retrieved here; the order was recalled from it and
  checked against the data: the end sites 5, 17 and 21 are constant in every file (no orientation), and in
  the right-arm exercises m07-m10 the largest ranges are at joints 11-13 (right upper arm, forearm, hand),
  while the left arm (6-9) barely moves. The component order is assumed to match Vicon's (Y, X, Z); this is
  an inference, not documented. Mapping: right shoulder = joint 11 -> columns 33, 34, 35, right elbow =
  joint 12 -> column 36 (left: joints 7, 8 -> columns 21-23 and 24). Sign +1.

Defects of the real files, as measured here over the benchmark set (Vicon m07-m10, s01-s05):

- No right-arm column (84, 85, 86, 90) jumps by more than 180 deg between frames: there is no +-180 wrap to
  unwrap in the arm DOFs. Jumps above 180 deg occur only in other columns (hand/radius/thorax, e.g. column
  116 of m08_s01_e10_inc, 134.4 -> -50.7 deg) and are Euler branch flips or dropouts; the Recording unwraps
  any > 180 deg jump and notes what remains (``all_columns=True`` shows them).
- Tracking dropouts coded as exact zeros in the arm columns: 30/121/48 leading frames in m10_s05_e02,
  m10_s05_e02_inc, m10_s02_e01, 29 trailing frames in m10_s05_e06_inc. They are cut (``trim_dropouts``).
  The thorax (columns 21-23) alone is zero in the first 9-63 frames of m07_s03_e01, m07_s04_e01, m10_s03_e01
  and of m07_s03_e01_inc, m07_s04_e01_inc, m07_s05_e01_inc, m10_s03_e01_inc, and in the last 3 of m08_s05_e10:
  cut too when the thorax is loaded (``joints``).
- Arm columns zero throughout: m10_s05_e01 (correct and incorrect), m10_s05_e07_inc, e08_inc, e10_inc: a
  recording with no movement; loads fine, fitting must refuse it.
- Single-frame steps of about 25 deg (2400-2550 deg/s) in right_shoulder_rotation (column 86) of
  m08_s01_e03_inc, e07_inc, e08_inc, e10_inc: reported (> 2000 deg/s) and left as recorded.
- m10_s05_e09_inc holds a single frame: not a valid recording; :func:`iter_arm_recordings` skips it with a
  warning.

Benchmark set
-------------
:func:`iter_arm_recordings` yields all UE-ADL trials (every task, each arm as recorded) and every UI-PRMD Vicon
m07-m10 file, correct and incorrect, under a data root laid out as ``/work/shared/data``.
"""

from __future__ import annotations

import io
import os
import re
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .files import InputFileError, read_text
from .io_csv import read_csv, read_table
from .recording import (
    ARM_DOFS_LEFT,
    ARM_DOFS_RIGHT,
    MissingJointsError,
    Recording,
    RecordingError,
    RecordingWarning,
    format_ranges,
)

__all__ = [
    "BUNDLED",
    "BUNDLED_DEFAULT",
    "FORMATS",
    "UE_ADL_COLUMNS",
    "UE_ADL_RATE_HZ",
    "UI_PRMD_KINECT_COLUMNS",
    "UI_PRMD_KINECT_RATE_HZ",
    "UI_PRMD_VICON_COLUMNS",
    "UI_PRMD_VICON_RATE_HZ",
    "UI_PRMD_VICON_JOINTS",
    "UI_PRMD_THORAX",
    "UI_PRMD_TRAINER_JOINTS",
    "UI_PRMD_KINECT_JOINTS",
    "UeAdlInfo",
    "UiPrmdInfo",
    "arm_recording_files",
    "bundled",
    "iter_arm_recordings",
    "load_arm_recording",
    "load_recording",
    "load_recording_for",
    "load_ue_adl",
    "load_ui_prmd",
]

UE_ADL_RATE_HZ = 100.0
UI_PRMD_VICON_RATE_HZ = 100.0
UI_PRMD_KINECT_RATE_HZ = 30.0

# canonical suffix -> UE-ADL header name (sign +1 for all; see the module docstring)
UE_ADL_COLUMNS: dict[str, str] = {
    "shoulder_flexion": "Shoulder flexion-extension",
    "shoulder_abduction": "Shoulder horiz abd-adduction",
    "shoulder_rotation": "Shoulder internal-external rotation",
    "elbow_flexion": "elbow flexion-extension",
}
UE_ADL_TASKS = {"F": "reach forward", "A": "reach across", "D": "drinking", "C": "comb hair"}

# side -> 0-based column indices for (shoulder_flexion, shoulder_abduction, shoulder_rotation, elbow_flexion)
UI_PRMD_VICON_COLUMNS: dict[str, tuple[int, int, int, int]] = {"R": (84, 85, 86, 90), "L": (81, 82, 83, 87)}
UI_PRMD_KINECT_COLUMNS: dict[str, tuple[int, int, int, int]] = {"R": (33, 34, 35, 36), "L": (21, 22, 23, 24)}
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

_UE_ADL_NAME = re.compile(r"^(ADL\d{3})([FADC])([LR])(\d+)angles\.csv$", re.IGNORECASE)
_UI_PRMD_NAME = re.compile(r"^(m\d{2})_(s\d{2})_e(\d{2})_angles(_inc)?\.txt(\.gz)?$", re.IGNORECASE)

FORMATS = ("auto", "csv", "ue-adl", "ui-prmd", "npy")


@dataclass(frozen=True, kw_only=True)
class UeAdlInfo:
    """Metadata of a UE-ADL trial, parsed from ``ADLnnn<Task><Side><Trial>angles.csv``.

    Attributes
    ----------
    participant : str
        e.g. ``'ADL007'``.
    task : str
        One letter: F reach forward, A reach across, D drinking, C comb hair.
    task_name : str
        The task in words.
    side : str
        ``'R'`` or ``'L'``: the arm recorded.
    trial : int or None
        Trial number (1-5); None when the name did not say.
    """

    participant: str | None
    task: str | None
    task_name: str | None
    side: str
    trial: int | None
    dataset: str = "ue-adl"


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
    """

    movement: str | None
    movement_name: str | None
    subject: str | None
    episode: int | None
    correct: bool
    sensor: str
    side: str
    dataset: str = "ui-prmd"


def _check_side(side: str | None, where: str) -> str | None:
    if side is None:
        return None
    s = str(side).strip().upper()
    if s in ("R", "RIGHT"):
        return "R"
    if s in ("L", "LEFT"):
        return "L"
    raise RecordingError(f"{where}: side must be 'R' or 'L', got {side!r}")


def _canonical(side: str) -> tuple[str, ...]:
    return ARM_DOFS_RIGHT if side == "R" else ARM_DOFS_LEFT


def load_ue_adl(path: str | os.PathLike[str], *, side: str | None = None) -> Recording:
    """Load the four arm DOFs of a UE-ADL angle file.

    Parameters
    ----------
    path : path-like
        ``ADLnnn<Task><Side><Trial>angles.csv`` (100 Hz, degrees, no time column).
    side : {'R', 'L'}, optional
        The arm recorded; by default read from the file name. Must agree with the name when both say.

    Returns
    -------
    Recording
        ``joint_names`` = the side's canonical arm DOFs, ``angles_rad`` shape (n_frames, 4) [rad], time
        ``k / 100`` s, ``info`` a :class:`UeAdlInfo`.

    Raises
    ------
    RecordingError
        If the side cannot be told, a needed column is missing, or the data are invalid.
    """
    p = str(path)
    m = _UE_ADL_NAME.match(os.path.basename(p))
    name_side = m.group(3).upper() if m else None
    side_arg = _check_side(side, p)
    if side_arg is not None and name_side is not None and side_arg != name_side:
        raise RecordingError(f"{p}: side={side_arg!r} contradicts the file name, which says {name_side!r}")
    the_side = side_arg or name_side
    if the_side is None:
        raise RecordingError(
            f"{p}: cannot tell the side from the file name (expected ADLnnn<Task><Side><Trial>angles.csv); "
            "pass side='R' or side='L'"
        )
    table = read_table(p)
    missing = [col for col in UE_ADL_COLUMNS.values() if col not in table.header]
    if missing:
        raise RecordingError(
            f"{p}: not a UE-ADL angle file: missing column(s) {', '.join(map(repr, missing))} "
            f"(header: {', '.join(table.header)})"
        )
    idx = [table.header.index(UE_ADL_COLUMNS[key]) for key in UE_ADL_COLUMNS]
    raw = table.values[:, idx]
    names = _canonical(the_side)
    for j, col in enumerate(idx):
        bad = np.flatnonzero(~np.isfinite(raw[:, j]))
        if bad.size:
            raise RecordingError(
                f"{p}: column {table.header[col]!r} has {bad.size} NaN/inf values "
                f"(lines {format_ranges(bad, offset=2)})"
            )
    task = m.group(2).upper() if m else None
    info = UeAdlInfo(
        participant=m.group(1).upper() if m else None,
        task=task,
        task_name=UE_ADL_TASKS.get(task) if task else None,
        side=the_side,
        trial=int(m.group(4)) if m else None,
    )
    return Recording.from_array(raw, joint_names=names, rate_hz=UE_ADL_RATE_HZ, unit="deg", source=p, info=info)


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
"""The 22 Kinect joints in column order (inferred; see the module docstring)."""


def _all_column_names(sensor: str) -> tuple[str, ...]:
    if sensor == "vicon":
        return tuple(f"{j}.{ax}" for j in UI_PRMD_VICON_JOINTS for ax in ("Y", "X", "Z"))
    return tuple(f"{j}.{k}" for j in UI_PRMD_KINECT_JOINTS for k in ("c0", "c1", "c2"))


def _ui_prmd_columns(p: str, sensor: str, side: str, joints) -> tuple[tuple[str, ...], list[int]]:
    """Names and 0-based column indices of ``joints`` (canonical arm names of ``side`` or ``<joint>.<axis>``)."""
    wanted = (joints,) if isinstance(joints, str) else tuple(joints)
    if not wanted:
        raise RecordingError(f"{p}: joints is empty; name at least one column (e.g. {_canonical(side)[0]!r})")
    if len(set(wanted)) != len(wanted):
        raise RecordingError(f"{p}: joints lists a column twice: {wanted!r}")
    arm_cols = (UI_PRMD_VICON_COLUMNS if sensor == "vicon" else UI_PRMD_KINECT_COLUMNS)[side]
    index = dict(zip(_canonical(side), arm_cols))
    index.update({name: j for j, name in enumerate(_all_column_names(sensor))})
    unknown = [n for n in wanted if not isinstance(n, str) or n not in index]
    if unknown:
        example = "thorax.Y" if sensor == "vicon" else "chest.c0"
        raise MissingJointsError(
            f"{p}: no column(s) {', '.join(map(repr, unknown))} in a UI-PRMD {sensor} file; name the arm DOFs "
            f"({', '.join(_canonical(side))}) or any column as <joint>.<axis> (e.g. {example!r})"
        )
    return wanted, [index[n] for n in wanted]


def _dropout_groups(names: Sequence[str], side: str) -> list[list[int]]:
    """Columns that drop out together: the four arm DOFs as one group, every other joint's loaded axes as one."""
    arm = set(_canonical(side))
    groups: dict[str, list[int]] = {}
    for j, name in enumerate(names):
        groups.setdefault("arm" if name in arm else name.split(".")[0], []).append(j)
    return list(groups.values())


def _zero_runs(raw: np.ndarray, groups: Sequence[Sequence[int]]) -> tuple[int, int, np.ndarray]:
    """Leading and trailing counts of dropout rows, and the interior such rows: rows in which every column of
    some group is exactly 0."""
    zero = np.zeros(raw.shape[0], dtype=bool)
    for g in groups:
        zero |= (raw[:, list(g)] == 0.0).all(axis=1)
    n = zero.size
    lead = int(np.argmin(zero)) if not zero.all() else n
    trail = int(np.argmin(zero[::-1])) if not zero.all() else n
    interior = np.flatnonzero(zero[lead : n - trail]) + lead if lead < n else np.empty(0, dtype=int)
    return lead, trail, interior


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
    the_side = _check_side(side, p)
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
    m = _UI_PRMD_NAME.match(base)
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
    names = _canonical(the_side)
    if joints is not None:
        names, cols = _ui_prmd_columns(p, sensor, the_side, joints)
    raw = data[:, list(cols)]
    notes: list[str] = []
    t0_s = 0.0
    if trim_dropouts:
        lead, trail, interior = _zero_runs(raw, _dropout_groups(names, the_side))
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


def _detect_format(p: str) -> str:
    base = os.path.basename(p).lower()
    if base.endswith((".npy", ".npz")):
        return "npy"
    if _UI_PRMD_NAME.match(os.path.basename(p)) or base.endswith((".txt", ".txt.gz")):
        return "ui-prmd"
    if base.endswith(".csv"):
        if _UE_ADL_NAME.match(os.path.basename(p)):
            return "ue-adl"
        try:
            with open(p, encoding="utf-8-sig", errors="replace") as fh:
                first = fh.readline(1 << 16)  # the header only, never a whole stream
        except OSError:
            return "csv"
        if UE_ADL_COLUMNS["shoulder_flexion"] in first:
            return "ue-adl"
        return "csv"
    raise RecordingError(
        f"{p}: cannot tell the format from the name; pass format= one of {', '.join(FORMATS[1:])}"
    )


def _load_npy(p: str, rate_hz: float | None, unit: str, joints: Sequence[str] | None) -> Recording:
    try:
        loaded = np.load(p, allow_pickle=False)
    except FileNotFoundError:
        raise RecordingError(f"{p}: file not found") from None
    except (ValueError, OSError) as exc:
        raise RecordingError(f"{p}: not a numpy .npy/.npz file: {exc}") from None
    time_s = None
    names = list(joints) if joints is not None else None
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            keys = list(loaded.files)
            if "angles" in keys:
                angles = loaded["angles"]
            elif len(keys) == 1:
                angles = loaded[keys[0]]
            else:
                raise RecordingError(f"{p}: .npz needs an 'angles' array (has {', '.join(keys)})")
            if "time_s" in keys:
                time_s = loaded["time_s"]
            if names is None and "joint_names" in keys:
                names = [str(x) for x in loaded["joint_names"]]
    else:
        angles = loaded
    if names is None:
        raise RecordingError(f"{p}: a numpy array carries no joint names; pass joints=[...] (--joints)")
    if time_s is None and rate_hz is None:
        raise RecordingError(f"{p}: a numpy array carries no time; pass rate_hz (--rate)")
    if time_s is not None and rate_hz is not None:
        raise RecordingError(f"{p}: the .npz has time_s; do not pass rate_hz as well")
    return Recording.from_array(angles, joint_names=names, rate_hz=rate_hz, time_s=time_s, unit=unit, source=p)


def load_recording(
    path: str | os.PathLike[str],
    *,
    format: str = "auto",
    rate_hz: float | None = None,
    unit: str | None = None,
    joints: Sequence[str] | None = None,
) -> Recording:
    """Load a recording in any supported format.

    Parameters
    ----------
    path : path-like
        The file.
    format : {'auto', 'csv', 'ue-adl', 'ui-prmd', 'npy'}
        'auto' decides by name: ``.npy``/``.npz`` -> npy; ``.txt``/``.txt.gz`` -> ui-prmd; ``ADL...angles.csv``
        or a CSV whose header has UE-ADL's columns -> ue-adl; other ``.csv`` -> the project's CSV format.
    rate_hz : float, optional
        Sampling rate [Hz] for files without time (CSV without a time column, .npy). The datasets have fixed
        rates; a different value is refused.
    unit : {'rad', 'deg'}, optional
        Angle unit of CSV / npy files (default 'rad'); the datasets are degrees (only None or 'deg' accepted).
    joints : sequence of str, optional
        Columns to keep, in order (CSV and UE-ADL: canonical names; UI-PRMD: canonical arm names or any column
        as ``<joint>.<axis>``, see :func:`load_ui_prmd`); for .npy/.npz without names, the names of the array's
        columns.

    Returns
    -------
    Recording

    Raises
    ------
    RecordingError
        For an unknown format or any error of the chosen loader.
    """
    p = str(path)
    if format not in FORMATS:
        raise RecordingError(f"{p}: unknown format {format!r}; expected one of {', '.join(FORMATS)}")
    fmt = _detect_format(p) if format == "auto" else format
    if fmt in ("ue-adl", "ui-prmd"):
        if unit not in (None, "deg"):
            raise RecordingError(f"{p}: {fmt} files are in degrees; unit={unit!r} cannot apply (leave it out)")
        rec = load_ue_adl(p) if fmt == "ue-adl" else load_ui_prmd(p, joints=joints)
        if rate_hz is not None and abs(rate_hz - rec.rate_hz) > 1e-6 * rec.rate_hz:
            raise RecordingError(f"{p}: {fmt} files are sampled at {rec.rate_hz:g} Hz; rate_hz={rate_hz:g} cannot apply")
        return rec.select(joints) if joints is not None and fmt == "ue-adl" else rec
    if fmt == "csv":
        return read_csv(p, rate_hz=rate_hz, unit=unit or "rad", joints=joints)
    return _load_npy(p, rate_hz, unit or "rad", joints)


def load_recording_for(path: str | os.PathLike[str], joint_names: Sequence[str]) -> Recording:
    """Load a recording for a comparison over ``joint_names``: a UI-PRMD file with these columns where it has them
    (by default :func:`load_recording` gives only its four arm DOFs, a reference may also need the thorax), any
    other file, or a UI-PRMD file without one of them, as :func:`load_recording` loads it (the comparison then says
    which joints are missing: :func:`tfs.trainer.features`)."""
    try:
        fmt = _detect_format(str(path))
    except RecordingError:
        fmt = None  # load_recording names the problem
    if fmt == "ui-prmd":
        try:
            return load_ui_prmd(path, joints=list(joint_names))
        except MissingJointsError:
            pass
    return load_recording(path)


def _ue_adl_files(root: Path) -> list[Path]:
    return sorted(
        f for f in (root / "ue-adl").glob("ADL*/*angles.csv") if _UE_ADL_NAME.match(f.name)
    )


def _ui_prmd_vicon_arm_files(root: Path) -> list[Path]:
    out: list[Path] = []
    for folder in ("Segmented Movements", "Incorrect Segmented Movements"):
        for f in (root / "ui-prmd" / folder / "Vicon" / "Angles").glob("m*_angles*.txt*"):
            m = _UI_PRMD_NAME.match(f.name)
            if m and m.group(1).lower() in ("m07", "m08", "m09", "m10"):
                out.append(f)
    return sorted(out)


def arm_recording_files(root: str | os.PathLike[str]) -> list[Path]:
    """Paths of the benchmark set's files under ``root`` (see :func:`iter_arm_recordings`), sorted.

    Parameters
    ----------
    root : path-like
        Folder holding ``ue-adl/`` and ``ui-prmd/``.
    """
    r = Path(root)
    return _ue_adl_files(r) + _ui_prmd_vicon_arm_files(r)


def load_arm_recording(path: str | os.PathLike[str]) -> Recording:
    """Load one file of the benchmark set (:func:`arm_recording_files`): a UE-ADL CSV or a UI-PRMD angle file."""
    p = Path(path)
    return load_ue_adl(p) if p.suffix == ".csv" else load_ui_prmd(p)


def iter_arm_recordings(
    root: str | os.PathLike[str], *, skip_invalid: bool = True
) -> Iterator[tuple[str, Recording]]:
    """Yield every arm recording of the benchmark set under a data root.

    The set: all UE-ADL trials (``ue-adl/ADL*/ADL*angles.csv``: every task, the arm each file records) and every
    UI-PRMD Vicon shoulder-exercise file m07-m10, correct and incorrect
    (``ui-prmd/{Segmented Movements,Incorrect Segmented Movements}/Vicon/Angles/``), right arm. Files are
    loaded lazily, in sorted order (UE-ADL first). Unwrapping warnings are emitted as the files load.

    Parameters
    ----------
    root : path-like
        Folder holding ``ue-adl/`` and ``ui-prmd/`` (e.g. ``/work/shared/data``).
    skip_invalid : bool
        A file that is not a valid recording (known case: ``m10_s05_e09_angles_inc.txt.gz`` holds a single
        frame) is skipped with a :class:`~tfs.recording.RecordingWarning` naming it and the reason (default),
        or its :class:`~tfs.recording.RecordingError` is raised (``False``).

    Yields
    ------
    (str, Recording)
        The path relative to ``root`` (POSIX separators) and the recording.

    Raises
    ------
    RecordingError
        If ``root`` holds neither dataset.
    """
    r = Path(root)
    files = arm_recording_files(r)
    if not files:
        raise RecordingError(f"{r}: no UE-ADL or UI-PRMD Vicon arm recordings found (expected ue-adl/ and ui-prmd/)")
    for f in files:
        rel = f.relative_to(r).as_posix()
        try:
            rec = load_arm_recording(f)
        except RecordingError as exc:
            if not skip_invalid:
                raise
            warnings.warn(f"skipped {rel}: {exc}", RecordingWarning, stacklevel=2)
            continue
        yield rel, rec


# --- bundled recordings -----------------------------------------------------------------------------------------
BUNDLED: dict[str, str] = {
    "ADL007DR2angles.csv": "UE-ADL drinking, right arm, participant ADL007 trial 2: four phases (reach cup, "
    "cup to mouth, back to table, hand home) with three clear near-zero-velocity points between them",
    "ADL007FR1angles.csv": "UE-ADL reach forward, right arm, participant ADL007 trial 1: one bell-shaped reach, "
    "the elbow extends by about 65 deg",
    "m07_s01_e01_angles.txt.gz": "UI-PRMD Vicon m07 (standing shoulder abduction), subject s01, episode 1, correct",
    "m07_s01_e01_angles_inc.txt.gz": "UI-PRMD Vicon m07, subject s01, episode 1, incorrect execution",
    "m08_s01_e01_angles.txt.gz": "UI-PRMD Vicon m08 (standing shoulder extension), subject s01, episode 1, correct: "
    "the Virtual Trainer's therapist in the demo report",
    "m08_s01_e01_angles_inc.txt.gz": "UI-PRMD Vicon m08, subject s01, episode 1, incorrect execution: the demo "
    "report's patient",
}
"""Recordings bundled in ``tfs/data/`` (unmodified copies; see ``tfs/data/README.md``), name -> description."""

BUNDLED_DEFAULT = "ADL007DR2angles.csv"
"""The default demo recording: a multi-phase drinking movement of the right arm."""


def bundled(name: str = BUNDLED_DEFAULT) -> Path:
    """Path of a recording bundled with the package.

    Parameters
    ----------
    name : str
        One of :data:`BUNDLED` (default :data:`BUNDLED_DEFAULT`).

    Returns
    -------
    Path
        The file inside the installed package (``tfs/data/<name>``).

    Raises
    ------
    RecordingError
        For an unknown name (the message lists the bundled ones) or a missing file.
    """
    if name not in BUNDLED:
        raise RecordingError(f"no bundled recording {name!r}; bundled: {', '.join(BUNDLED)}")
    path = Path(str(resources.files("tfs") / "data" / name))
    if not path.is_file():
        raise RecordingError(f"bundled recording {name!r} is missing from the installation ({path})")
    return path
