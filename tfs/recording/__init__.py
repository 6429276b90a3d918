"""Recorded joint-angle trajectories: the validated input of learning and segmentation.

A :class:`Recording` (:mod:`~tfs.recording.trajectory`) is an immutable value: sample times [s], joint names
and joint angles [rad], plus where it came from. Construction validates and repairs what later stages rely on
(:mod:`~tfs.recording.validation`: shapes, finite values, strictly increasing times without gaps, unique names,
angle wraps unwrapped, fast steps reported); the declared angle unit is checked where it is declared
(:mod:`~tfs.recording.angles`). Errors, warnings and the sample ranges messages name are in
:mod:`~tfs.recording.errors`.

Canonical arm DOF names (the paper's four DOFs per arm, §3.4) are :data:`ARM_DOFS_RIGHT` and
:data:`ARM_DOFS_LEFT`; dataset loaders (:mod:`tfs.datasets`) map their columns onto them.
"""

from .angles import ARM_DOFS_LEFT, ARM_DOFS_RIGHT, MAX_PLAUSIBLE_RAD, implausible_angle, to_radians
from .errors import MissingJointsError, RecordingError, RecordingWarning, format_ranges
from .trajectory import Recording
from .validation import GAP_FACTOR, MIN_SAMPLES, RESIDUAL_JUMP_RAD, SPIKE_SPEED_RAD_S, WRAP_JUMP_RAD

__all__ = [
    "ARM_DOFS_LEFT",
    "ARM_DOFS_RIGHT",
    "GAP_FACTOR",
    "MAX_PLAUSIBLE_RAD",
    "MIN_SAMPLES",
    "MissingJointsError",
    "Recording",
    "RecordingError",
    "RecordingWarning",
    "RESIDUAL_JUMP_RAD",
    "SPIKE_SPEED_RAD_S",
    "WRAP_JUMP_RAD",
    "format_ranges",
    "implausible_angle",
    "to_radians",
]
