"""The benchmark set: every arm recording of the two datasets under a data root (:func:`iter_arm_recordings`).

All UE-ADL trials (every task, each arm as recorded) and every UI-PRMD Vicon m07-m10 file, correct and
incorrect, under a data root laid out as ``/work/shared/data`` (``ue-adl/``, ``ui-prmd/``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator
from pathlib import Path

from ..recording import Recording, RecordingError, RecordingWarning
from .ue_adl import UE_ADL_NAME, load_ue_adl
from .ui_prmd import UI_PRMD_NAME, load_ui_prmd

__all__ = ["arm_recording_files", "load_arm_recording", "iter_arm_recordings"]


def _ue_adl_files(root: Path) -> list[Path]:
    """The UE-ADL angle files under ``root/ue-adl``, sorted."""
    return sorted(
        f for f in (root / "ue-adl").glob("ADL*/*angles.csv") if UE_ADL_NAME.match(f.name)
    )


def _ui_prmd_vicon_arm_files(root: Path) -> list[Path]:
    """The UI-PRMD Vicon angle files of m07-m10 (correct and incorrect) under ``root/ui-prmd``, sorted."""
    out: list[Path] = []
    for folder in ("Segmented Movements", "Incorrect Segmented Movements"):
        for f in (root / "ui-prmd" / folder / "Vicon" / "Angles").glob("m*_angles*.txt*"):
            m = UI_PRMD_NAME.match(f.name)
            if m and m.group(1).lower() in ("m07", "m08", "m09", "m10"):
                out.append(f)
    return sorted(out)


def arm_recording_files(root: str | os.PathLike[str]) -> list[Path]:
    """Paths of the benchmark set's files under ``root`` (see :func:`iter_arm_recordings`), sorted.

    Parameters
    ----------
    root : path-like
        Folder holding ``ue-adl/`` and ``ui-prmd/``.

    Returns
    -------
    list of pathlib.Path
        UE-ADL files first, then UI-PRMD.
    """
    r = Path(root)
    return _ue_adl_files(r) + _ui_prmd_vicon_arm_files(r)


def load_arm_recording(path: str | os.PathLike[str]) -> Recording:
    """Load one file of the benchmark set (:func:`arm_recording_files`).

    Parameters
    ----------
    path : path-like
        A UE-ADL CSV or a UI-PRMD angle file.

    Returns
    -------
    Recording
        The four arm DOFs.
    """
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
