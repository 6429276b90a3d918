"""Any supported file as a recording: format detection (:func:`detect_format`) and the one loader
(:func:`load_recording`) for the project's CSV, UE-ADL, UI-PRMD and numpy files."""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

from ..io_csv import read_csv
from ..recording import MissingJointsError, Recording, RecordingError
from .ue_adl import UE_ADL_COLUMNS, UE_ADL_NAME, load_ue_adl
from .ui_prmd import UI_PRMD_NAME, load_ui_prmd

__all__ = ["FORMATS", "detect_format", "load_recording", "load_recording_for"]

FORMATS = ("auto", "csv", "ue-adl", "ui-prmd", "npy")
"""The ``format`` values of :func:`load_recording` (``'auto'``: :func:`detect_format`)."""


def detect_format(p: str) -> str:
    """The format of file ``p``, told by its name and, for a CSV, its header line.

    Parameters
    ----------
    p : str
        The file.

    Returns
    -------
    str
        ``'npy'`` (``.npy``/``.npz``), ``'ui-prmd'`` (a UI-PRMD name or ``.txt``/``.txt.gz``), ``'ue-adl'`` (a
        UE-ADL name or a CSV whose header has UE-ADL's columns) or ``'csv'`` (the project's CSV format).

    Raises
    ------
    RecordingError
        The name tells no format.
    """
    base = os.path.basename(p).lower()
    if base.endswith((".npy", ".npz")):
        return "npy"
    if UI_PRMD_NAME.match(os.path.basename(p)) or base.endswith((".txt", ".txt.gz")):
        return "ui-prmd"
    if base.endswith(".csv"):
        if UE_ADL_NAME.match(os.path.basename(p)):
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
    """A recording from a ``.npy`` array (joints and rate given) or a ``.npz`` with ``angles`` (and optionally
    ``time_s`` and ``joint_names``)."""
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
        Columns to keep, in order (CSV and UE-ADL: canonical names, for UE-ADL also those of
        :data:`tfs.datasets.UE_ADL_EXTRA_COLUMNS`; UI-PRMD: canonical arm names or any column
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
    fmt = detect_format(p) if format == "auto" else format
    if fmt in ("ue-adl", "ui-prmd"):
        if unit not in (None, "deg"):
            raise RecordingError(f"{p}: {fmt} files are in degrees; unit={unit!r} cannot apply (leave it out)")
        rec = load_ue_adl(p, all_columns=joints is not None) if fmt == "ue-adl" else load_ui_prmd(p, joints=joints)
        if rate_hz is not None and abs(rate_hz - rec.rate_hz) > 1e-6 * rec.rate_hz:
            raise RecordingError(f"{p}: {fmt} files are sampled at {rec.rate_hz:g} Hz; rate_hz={rate_hz:g} cannot apply")
        return rec.select(joints) if joints is not None and fmt == "ue-adl" else rec
    if fmt == "csv":
        return read_csv(p, rate_hz=rate_hz, unit=unit or "rad", joints=joints)
    return _load_npy(p, rate_hz, unit or "rad", joints)


def load_recording_for(path: str | os.PathLike[str], joint_names: Sequence[str]) -> Recording:
    """Load a recording for a comparison over ``joint_names``.

    A UI-PRMD file is loaded with these columns where it has them (by default :func:`load_recording` gives only
    its four arm DOFs, a reference may also need the thorax); any other file, or a UI-PRMD file without one of
    them, as :func:`load_recording` loads it (the comparison then says which joints are missing:
    :func:`tfs.trainer.features`).

    Parameters
    ----------
    path : path-like
        The file.
    joint_names : sequence of str
        The joints of the reference it will be compared with.

    Returns
    -------
    Recording
    """
    try:
        fmt = detect_format(str(path))
    except RecordingError:
        fmt = None  # load_recording names the problem
    if fmt == "ui-prmd":
        try:
            return load_ui_prmd(path, joints=list(joint_names))
        except MissingJointsError:
            pass
    return load_recording(path)
