"""The recordings bundled with the package in ``tfs/data/`` (unmodified copies; ``tfs/data/README.md``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..recording import RecordingError

__all__ = ["BUNDLED", "BUNDLED_DEFAULT", "bundled"]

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
