"""Loaders for the two public datasets of real arm movements, and the recordings bundled with the package.

Every loader returns a :class:`~tfs.recording.Recording` with canonical DOF names
(:data:`~tfs.recording.ARM_DOFS_RIGHT`, :data:`~tfs.recording.ARM_DOFS_LEFT`), angles in radians, and the file's
metadata in ``Recording.info``. Values are taken as recorded: every mapping has sign +1 (no column is negated).

- :mod:`~tfs.datasets.ue_adl`: UE-ADL (activities of daily living), :func:`load_ue_adl`;
- :mod:`~tfs.datasets.ui_prmd`: UI-PRMD (rehabilitation exercises, Vicon and Kinect), :func:`load_ui_prmd`;
- :mod:`~tfs.datasets.formats`: any supported file by its format, :func:`load_recording`;
- :mod:`~tfs.datasets.benchmark`: the benchmark set under a data root, :func:`iter_arm_recordings`;
- :mod:`~tfs.datasets.bundled_files`: the recordings shipped in ``tfs/data/``, :func:`bundled`.

The defects of the real files the loaders were built against are in ``docs/measurements/datasets.md``.
"""

from .benchmark import arm_recording_files, iter_arm_recordings, load_arm_recording
from .bundled_files import BUNDLED, BUNDLED_DEFAULT, bundled
from .formats import FORMATS, detect_format, load_recording, load_recording_for
from .ue_adl import UE_ADL_COLUMNS, UE_ADL_EXTRA_COLUMNS, UE_ADL_RATE_HZ, UE_ADL_TASKS, UeAdlInfo, load_ue_adl
from .ui_prmd import (
    UI_PRMD_KINECT_COLUMNS,
    UI_PRMD_KINECT_JOINTS,
    UI_PRMD_KINECT_RATE_HZ,
    UI_PRMD_MOVEMENTS,
    UI_PRMD_THORAX,
    UI_PRMD_TRAINER_JOINTS,
    UI_PRMD_VICON_COLUMNS,
    UI_PRMD_VICON_JOINTS,
    UI_PRMD_VICON_RATE_HZ,
    UiPrmdInfo,
    load_ui_prmd,
)

__all__ = [
    "BUNDLED",
    "BUNDLED_DEFAULT",
    "FORMATS",
    "UE_ADL_COLUMNS",
    "UE_ADL_EXTRA_COLUMNS",
    "UE_ADL_RATE_HZ",
    "UE_ADL_TASKS",
    "UI_PRMD_KINECT_COLUMNS",
    "UI_PRMD_KINECT_RATE_HZ",
    "UI_PRMD_VICON_COLUMNS",
    "UI_PRMD_VICON_RATE_HZ",
    "UI_PRMD_VICON_JOINTS",
    "UI_PRMD_THORAX",
    "UI_PRMD_TRAINER_JOINTS",
    "UI_PRMD_KINECT_JOINTS",
    "UI_PRMD_MOVEMENTS",
    "UeAdlInfo",
    "UiPrmdInfo",
    "arm_recording_files",
    "bundled",
    "detect_format",
    "iter_arm_recordings",
    "load_arm_recording",
    "load_recording",
    "load_recording_for",
    "load_ue_adl",
    "load_ui_prmd",
]
