r"""Which exercise a recording is (:func:`classify`), and the trajectory-space baseline (:func:`trajectory_rmse`).

Recognition takes the reference with the smallest :func:`recognition_distance`, the RMS z of shape, start posture
and heading (the unit vector of each segment's goal displacement), among the references whose joints the
recording has and whose segments it can hold. Amplitude and timing are left out: an incorrect execution with a
smaller range of motion is still the same exercise, and the heading (the plane of movement) tells exercises
apart whatever the range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .features import Features, features
from .reference import Reference
from .settings import TrainerError

__all__ = ["RECOGNITION_GROUPS", "Recognition", "recognition_distance", "classify", "trajectory_rmse"]

RECOGNITION_GROUPS = ("shape", "start", "heading")
"""Feature groups of the recognition distance (:func:`recognition_distance`): the course, the start posture and
the direction of movement, not its size or speed (an incorrect execution with a smaller range of motion is still
the same exercise)."""


@dataclass(frozen=True)
class Recognition:
    """The result of :func:`classify`.

    Parameters
    ----------
    reference : Reference
        The nearest reference.
    distance : float
        Its recognition distance (:func:`recognition_distance`, in spreads of its demonstrations).
    """

    reference: Reference
    distance: float


def recognition_distance(ref: Reference, f: Features) -> float:
    r"""Mean over :data:`RECOGNITION_GROUPS` of the RMS z-score of ``f``.

    .. math:: d = \frac{1}{3} \sum_{g \in \{shape, start, heading\}} \sqrt{\overline{z_g^2}}

    Parameters
    ----------
    ref : Reference
    f : Features
        Aligned to ``ref`` (:meth:`Reference.align`).

    Returns
    -------
    float
    """
    z = ref.z(f, RECOGNITION_GROUPS)
    return float(np.mean([np.sqrt(np.mean(z[g] ** 2)) for g in RECOGNITION_GROUPS]))


def classify(recording, references: Sequence[Reference]) -> Recognition:
    """The reference closest to ``recording`` by :func:`recognition_distance` (each reference's cyclic alignment).

    References whose joints the recording lacks, or whose segments it cannot hold, are skipped.

    Parameters
    ----------
    recording : tfs.recording.Recording
    references : sequence of Reference
        The candidate exercises.

    Returns
    -------
    Recognition
        The nearest reference and its recognition distance.

    Raises
    ------
    TrainerError
        No reference can be compared with the recording (the message gives the first reasons).
    """
    best, best_d, reasons = None, math.inf, []
    for ref in references:
        try:
            f = features(recording, ref.n_segments, joint_names=ref.joint_names, settings=ref.settings)
        except TrainerError as exc:
            reasons.append(f"{ref.name}: {exc}")
            continue
        d = recognition_distance(ref, ref.align(f))
        if d < best_d:
            best, best_d = ref, d
    if best is None:
        raise TrainerError("no reference can be compared with this recording: " + "; ".join(reasons[:5]))
    return Recognition(reference=best, distance=best_d)


def trajectory_rmse(recording, references: Sequence, *, n_grid: int = 101) -> float:
    """Trajectory-space baseline: joint-angle RMSE [rad] to the nearest reference after time normalisation.

    Each execution (whole recording) is resampled onto ``n_grid`` points of normalised time, so a slower execution
    is compared sample by sample with the same phase of the reference (without it, any speed difference would be
    an error everywhere); angles are absolute (the start posture counts, as a therapist sees it).

    Parameters
    ----------
    recording : tfs.recording.Recording
        The execution to score.
    references : sequence of tfs.recording.Recording
        Correct executions with (at least) the recording's joints.
    n_grid : int
        Samples of normalised time.

    Returns
    -------
    float
        The smallest RMSE over the references [rad].
    """
    def norm(r):
        """The angles of ``r`` on ``n_grid`` points of normalised time."""
        Q = np.asarray(r.select(recording.joint_names).angles_rad if r is not recording else r.angles_rad)
        x = np.linspace(0, 1, Q.shape[0])
        xs = np.linspace(0, 1, n_grid)
        return np.column_stack([np.interp(xs, x, Q[:, d]) for d in range(Q.shape[1])])

    q = norm(recording)
    return float(min(np.sqrt(np.mean((norm(r) - q) ** 2)) for r in references))
