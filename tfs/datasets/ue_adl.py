"""UE-ADL: upper-limb activities of daily living (GitHub MiaH-kin/UE_ADLdatabase, MIT licence).

Files ``ADLnnn<Task><Side><Trial>angles.csv``: one header row, no time column, 100 Hz (Vicon), angles in
degrees; some headers start with a UTF-8 byte-order mark (read with ``utf-8-sig``). Task F = reach forward,
A = reach across, D = drinking, C = comb hair; side L/R; trial 1-5. Columns are found by header name; every
mapping has sign +1 (no column is negated), the observed direction of each is stated so that a robot mapping
can fix its own signs:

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

With ``all_columns=True`` the other six angle columns come too (:data:`UE_ADL_EXTRA_COLUMNS`), named
``<side>_scapula_X`` ... ``<side>_wrist_deviation`` and kept as recorded (sign +1); the dataset documents neither
their axes nor their signs (the convention a robot map assumes for them is stated with the map,
``robots/data/joint_maps/README.md``).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np

from ..io_csv import read_table
from ..recording import Recording, RecordingError, format_ranges
from .common import canonical_arm, check_side

__all__ = ["UE_ADL_RATE_HZ", "UE_ADL_COLUMNS", "UE_ADL_EXTRA_COLUMNS", "UE_ADL_TASKS", "UE_ADL_NAME", "UeAdlInfo",
           "load_ue_adl"]

UE_ADL_RATE_HZ = 100.0
"""Sampling rate of every UE-ADL file [Hz]."""

UE_ADL_COLUMNS: dict[str, str] = {
    "shoulder_flexion": "Shoulder flexion-extension",
    "shoulder_abduction": "Shoulder horiz abd-adduction",
    "shoulder_rotation": "Shoulder internal-external rotation",
    "elbow_flexion": "elbow flexion-extension",
}
"""Canonical DOF suffix to UE-ADL header name (sign +1 for all; module docstring)."""

UE_ADL_EXTRA_COLUMNS: dict[str, str] = {
    "scapula_X": "Scap_X",
    "scapula_Y": "Scap_Y",
    "scapula_Z": "Scap_Z",
    "forearm_rotation": "forearm pronation-supination",
    "wrist_flexion": "wrist flexion-extension",
    "wrist_deviation": "wrist radial-ulnar deviation",
}
"""DOF name suffix (after ``right_`` / ``left_``) to UE-ADL header name of the columns beyond the four arm DOFs,
loaded with ``all_columns=True`` as recorded (sign +1)."""

UE_ADL_TASKS = {"F": "reach forward", "A": "reach across", "D": "drinking", "C": "comb hair"}
"""Task letter of the file name to the task in words."""

UE_ADL_NAME = re.compile(r"^(ADL\d{3})([FADC])([LR])(\d+)angles\.csv$", re.IGNORECASE)
"""A UE-ADL file name: participant, task, side, trial."""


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
    dataset : str
        ``'ue-adl'``.
    """

    participant: str | None
    task: str | None
    task_name: str | None
    side: str
    trial: int | None
    dataset: str = "ue-adl"


def load_ue_adl(path: str | os.PathLike[str], *, side: str | None = None, all_columns: bool = False) -> Recording:
    """Load the four arm DOFs of a UE-ADL angle file (and its other angle columns with ``all_columns``).

    Parameters
    ----------
    path : path-like
        ``ADLnnn<Task><Side><Trial>angles.csv`` (100 Hz, degrees, no time column).
    side : {'R', 'L'}, optional
        The arm recorded; by default read from the file name. Must agree with the name when both say.
    all_columns : bool
        Also the file's columns of :data:`UE_ADL_EXTRA_COLUMNS` (those it has), after the arm DOFs.

    Returns
    -------
    Recording
        ``joint_names`` = the side's canonical arm DOFs (then, with ``all_columns``, ``<side>_scapula_X`` ...
        ``<side>_wrist_deviation``), ``angles_rad`` shape (n_frames, 4 or more) [rad], time
        ``k / 100`` s, ``info`` a :class:`UeAdlInfo`.

    Raises
    ------
    RecordingError
        If the side cannot be told, a needed column is missing, or the data are invalid.
    """
    p = str(path)
    m = UE_ADL_NAME.match(os.path.basename(p))
    name_side = m.group(3).upper() if m else None
    side_arg = check_side(side, p)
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
    names = canonical_arm(the_side)
    if all_columns:
        prefix = names[0].split("_", 1)[0] + "_"
        extra = [key for key, col in UE_ADL_EXTRA_COLUMNS.items() if col in table.header]
        idx += [table.header.index(UE_ADL_EXTRA_COLUMNS[key]) for key in extra]
        names = tuple(names) + tuple(prefix + key for key in extra)
    raw = table.values[:, idx]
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
