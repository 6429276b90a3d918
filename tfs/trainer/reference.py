r"""References: the mean features of correct demonstrations, their spread, and a learned direction.

A :class:`Reference` holds the mean features (:meth:`tfs.trainer.features.Features.vector`) of one or several
correct demonstrations and their spread (standard deviation, floored by :data:`SPREAD_FLOORS`, which is all a
one-demonstration reference has). Every feature is z-scored by the spread, and two deviations are measured:

- **unsupervised** (:func:`unsupervised_deviation`): the mean over the groups g (shape, amplitude, start,
  timing) of the RMS z of the group,

  .. math:: D = \frac{1}{4} \sum_g \sqrt{\overline{z_g^2}} ,

  0 at the reference;
- **learned** (:func:`learned_deviation`, when :func:`make_reference` is also given incorrect executions): an
  L2-regularised logistic regression (:func:`tfs.trainer.logistic.fit_logistic`, ``l2`` of the settings) on
  the design :math:`\phi(z)` (:func:`_design`: the signed z-scores, plus |z| of every goal and the RMS z of the
  shape per segment and DOF, a deviation of either sign: too much or too little abduction) learns a direction
  w; :math:`s = \phi(z) \cdot w`, 0 at the reference mean. ``s_half`` is the midpoint between the median s of
  the correct and of the incorrect training executions.

**Cyclic alignment** (:meth:`Reference.align`): when the demonstrations are closed cycles (net displacement
below :data:`CYCLIC_RATIO` of the largest segment's), a recording is compared in the cyclic shift of its K
segments (:meth:`~tfs.trainer.features.Features.shifted`) with the smallest unsupervised deviation, and the
reference's demonstrations are aligned to their own mean before averaging (3 rounds): the same out-and-back
exercise started from the other end (UI-PRMD m09: s01 starts at the external end, s02-s05 at the internal
end) is then one mode.

**Joints.** A UI-PRMD shoulder exercise is done wrong with the trunk as much as with the arm (leaning or
twisting to reach the range), so its references are over the four arm DOFs and the thorax
(:data:`tfs.datasets.UI_PRMD_TRAINER_JOINTS`; ``tfs compare --make-reference ... --joints ui-prmd``).
The measurements behind these choices are in ``docs/measurements/trainer.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from .. import __version__
from ..segmentation import segment
from .features import Features, features
from .logistic import fit_logistic
from .settings import DEFAULT_TRAINER, TrainerError, TrainerSettings

__all__ = ["GROUPS", "SPREAD_FLOORS", "HEADING_FLOOR", "CYCLIC_RATIO", "MIXTURE_RATIO", "Reference",
           "unsupervised_deviation", "learned_deviation", "make_reference", "reference_from_features", "segment_count"]

SPREAD_FLOORS = {"shape": math.radians(1.0), "amplitude": math.radians(5.0), "start": math.radians(5.0),
                 "timing": math.log(1.15)}
"""Smallest spread per feature group: 1 deg per gram coordinate of the shape (the fit error is ~0.1-0.6 deg),
5 deg of amplitude and of start posture (marker placement differs this much between sessions), 15 % of duration.
A one-demonstration reference has only these."""

GROUPS = ("shape", "amplitude", "start", "timing")
"""Feature groups of the unsupervised deviation and of the learner's z-scores."""

HEADING_FLOOR = 0.1
"""Smallest spread of the heading (unit vector of a segment's goal displacement over the DOFs): 0.1 is about
6 deg of the direction of movement in joint space."""

MIXTURE_RATIO = 0.5
"""A closed cycle's aligned mean goals shorter than this fraction of the demonstrations' (median) are a mixture
of the two ends of the cycle (one person in three started at the other end: about a third); the alignment then
restarts from the direction of a medoid (:func:`_direction_aligned`)."""

CYCLIC_RATIO = 0.25
"""A reference is a closed cycle (out and back) when its demonstrations' net displacement over all segments is
below this fraction of their largest segment's displacement (median over the demonstrations)."""


@dataclass(frozen=True, kw_only=True)
class Reference:
    """Mean features and spread of correct demonstrations, optionally with a learned direction.

    Parameters
    ----------
    name : str
        The exercise (e.g. ``'m07'`` or ``'drinking'``).
    joint_names : tuple of str
        The D DOFs, in order.
    n_segments : int
        K.
    mean : dict of str to ndarray
        Feature means per group (flat vectors, :meth:`~tfs.trainer.features.Features.vector`).
    spread : dict of str to ndarray
        Feature spreads per group, floored by :data:`SPREAD_FLOORS` and :data:`HEADING_FLOOR`.
    trajectory : ndarray, shape (K, n_grid, D)
        Mean angles on normalised time [rad] (for plots and words).
    direction : ndarray or None
        Learned w on the learner's design (:func:`_design`); None without incorrect executions.
    s_half : float or None
        The learned deviation that scores 50 (with ``direction``).
    n_demos : int
        Correct demonstrations averaged.
    n_incorrect : int
        Incorrect executions the direction was learned from.
    settings : TrainerSettings
        The representation the features were computed with.
    provenance : dict
        Sources, skipped demonstrations and software version.
    cyclic : bool
        A closed cycle: a recording is compared in the cyclic shift of its segments that fits best
        (:meth:`align`).
    probability : tuple of float or None
        (a, b) of the calibrated probability that an execution is incorrect, :math:`\\sigma(a\\, s / s_{half} + b)`,
        fitted on held-out executions (:mod:`tfs.trainer.calibration`); None when not calibrated.
    accept : dict of str to float or None
        Per group of :data:`tfs.trainer.recognition.MATCH_GROUPS`, the largest RMS z of an execution of this
        exercise (:mod:`tfs.trainer.calibration`): a recording beyond it in any group is not this exercise
        ("none of these"); None: everything is accepted.
    """

    name: str
    joint_names: tuple
    n_segments: int
    mean: dict
    spread: dict
    trajectory: np.ndarray
    direction: np.ndarray | None = None
    s_half: float | None = None
    n_demos: int = 1
    n_incorrect: int = 0
    settings: TrainerSettings = field(default=DEFAULT_TRAINER)
    provenance: dict = field(default_factory=dict)
    cyclic: bool = False
    probability: tuple | None = None
    accept: dict | None = None

    def z(self, f: Features, groups: Sequence[str] = GROUPS) -> dict:
        """z-scores of the features of ``f``, :math:`z_g = (v_g - \\bar v_g) / \\sigma_g`.

        Parameters
        ----------
        f : Features
            Features of a recording over this reference's joints and segment count.
        groups : sequence of str
            The feature groups to score.

        Returns
        -------
        dict of str to ndarray
            Group name to flat array of z-scores.
        """
        v = f.vector(self.settings)
        return {g: (v[g] - self.mean[g]) / self.spread[g] for g in groups}

    def align(self, f: Features) -> Features:
        """``f`` in the cyclic shift of its segments with the smallest unsupervised deviation.

        An out-and-back exercise started from the other end is the same exercise; a reference that is not
        :attr:`cyclic` returns ``f`` itself.

        Parameters
        ----------
        f : Features

        Returns
        -------
        Features
        """
        if not self.cyclic or f.n_segments < 2:
            return f
        cands = [f.shifted(j) for j in range(f.n_segments)]
        return cands[int(np.argmin([unsupervised_deviation(self, c) for c in cands]))]


def _zcat(z: dict) -> np.ndarray:
    """The z-scores of :data:`GROUPS`, concatenated."""
    return np.concatenate([z[g] for g in GROUPS])


def _design(ref: "Reference", z: dict) -> np.ndarray:
    """The learner's input :math:`\\phi(z)`.

    The z-scores (signed), then the size of the deviation regardless of its sign: |z| of every goal and the RMS
    z of the shape per segment and DOF (an exercise can be done wrong both ways, e.g. too little or too much
    abduction, which one signed direction cannot score).

    Parameters
    ----------
    ref : Reference
    z : dict of str to ndarray
        :meth:`Reference.z` of the features.

    Returns
    -------
    ndarray
    """
    K, D = ref.n_segments, len(ref.joint_names)
    shape = np.sqrt(np.mean(z["shape"].reshape(K, D, -1) ** 2, axis=2)).ravel()
    return np.concatenate([_zcat(z), np.abs(z["amplitude"]), shape])


def learned_deviation(ref: "Reference", f: Features) -> float:
    """The learned deviation :math:`s = \\phi(z) \\cdot w`, 0 at the reference mean.

    Parameters
    ----------
    ref : Reference
        A reference with a learned direction.
    f : Features
        Already aligned (:meth:`Reference.align`).

    Returns
    -------
    float

    Raises
    ------
    TrainerError
        The reference has no learned direction.
    """
    if ref.direction is None:
        raise TrainerError(f"reference {ref.name!r} has no learned direction (built without incorrect executions)")
    return float(_design(ref, ref.z(f)) @ ref.direction)


def unsupervised_deviation(ref: Reference, f: Features) -> float:
    """D, the mean over the feature groups of the RMS z-score (module docstring).

    Parameters
    ----------
    ref : Reference
    f : Features
        Features of a recording (aligned or not).

    Returns
    -------
    float
    """
    z = ref.z(f)
    return float(np.mean([np.sqrt(np.mean(z[g] ** 2)) for g in GROUPS]))


def segment_count(correct: Sequence, joint_names: Sequence[str]) -> int:
    """K of a reference: the most common count of the paper's zero-velocity segmentation over ``correct``.

    Parameters
    ----------
    correct : sequence of Recording
        Correct demonstrations.
    joint_names : sequence of str
        The DOFs the segmentation looks at.

    Returns
    -------
    int

    Raises
    ------
    TrainerError
        None of the demonstrations can be segmented.
    """
    counts = []
    for r in correct:
        try:
            counts.append(segment(np.asarray(r.select(tuple(joint_names)).angles_rad), r.rate_hz).n_segments)
        except ValueError:
            continue
    if not counts:
        raise TrainerError("none of the correct demonstrations can be segmented")
    vals, cnt = np.unique(counts, return_counts=True)
    return int(vals[np.argmax(cnt)])


def make_reference(correct: Sequence, *, incorrect: Sequence = (), name: str | None = None,
                   n_segments: int | None = None, joint_names: Sequence[str] | None = None,
                   settings: TrainerSettings = DEFAULT_TRAINER, calibrate: bool = True) -> Reference:
    """Build a reference from one or several correct demonstrations (and optionally incorrect executions).

    With at least three demonstrations the reference also learns, from executions it scores without their
    person (:func:`tfs.trainer.calibration.held_out`: leave-one-subject-out when the recordings name their
    subjects, else three folds), its acceptance ("none of these") and, with incorrect executions, the
    calibrated probability that an execution is incorrect (:func:`tfs.trainer.calibration.calibrate`).

    Parameters
    ----------
    correct : sequence of Recording
        Correct executions of one exercise (same joints).
    incorrect : sequence of Recording
        Optional incorrect executions: a direction separating them is learned (with at least two usable of each).
    name : str, optional
        The exercise's name (default from the first recording's dataset info, else ``'exercise'``).
    n_segments : int, optional
        K (default: :func:`segment_count` of the correct demonstrations).
    joint_names : sequence of str, optional
        DOFs to use (default the first recording's).
    settings : TrainerSettings
        The representation and the learner's l2.
    calibrate : bool
        Learn the acceptance and the probability (with at least three usable demonstrations).

    Returns
    -------
    Reference

    Raises
    ------
    TrainerError
        No demonstration, or none that can be segmented or cut into K segments.
    """

    correct = list(correct)
    if not correct:
        raise TrainerError("make_reference needs at least one correct demonstration")
    names = tuple(joint_names) if joint_names is not None else tuple(correct[0].joint_names)
    if n_segments is None:
        n_segments = segment_count(correct, names)
    F, skipped, gc = [], [], []
    for j, r in enumerate(correct):
        try:
            F.append(features(r, n_segments, joint_names=names, settings=settings))
            gc.append(_person(r, j))
        except TrainerError as exc:
            if len(correct) == 1:
                raise
            skipped.append(str(exc))  # one unusable demonstration among several is left out, and said so
    if not F:
        raise TrainerError("none of the correct demonstrations can be cut into "
                           f"{n_segments} segment(s): {skipped[0]}")
    Fi, gi = [], []
    for j, r in enumerate(incorrect):
        try:
            Fi.append(features(r, n_segments, joint_names=names, settings=settings))
            gi.append(_person(r, len(correct) + j))
        except TrainerError:
            continue  # an incorrect execution that cannot even be cut teaches no direction
    if name is None:
        info = getattr(correct[0], "info", None)
        name = getattr(info, "movement", None) or getattr(info, "task_name", None) or "exercise"
    sensors = sorted({str(getattr(getattr(r, "info", None), "sensor", None) or "unknown") for r in correct})
    ref = reference_from_features(F, Fi, name=str(name), settings=settings,
                                  provenance={"sources": [str(getattr(r, "source", "")) for r in correct],
                                              "skipped": skipped, "software": f"tfs {__version__}",
                                              "sensor": ",".join(sensors)})
    if calibrate and len(F) >= 3:
        from .calibration import calibrate as _calibrate, held_out

        ref = _calibrate(ref, held_out(F, Fi, gc, gi, name=ref.name, settings=settings))
    return ref


def _person(recording, j: int) -> str:
    """The person of a recording for leaving people out (dataset subject or participant; else the j-th file)."""
    info = getattr(recording, "info", None)
    who = getattr(info, "subject", None) or getattr(info, "participant", None)
    return str(who) if who else f"recording {j}"


def _direction_aligned(F: Sequence[Features]) -> list:
    """Closed-cycle demonstrations in the cyclic shift whose goal displacements point the way of a medoid's.

    With one person in three starting from the other end (UI-PRMD m09, s01) the plain mean of the demonstrations
    is a mixture of the two directions (a third of the rotation, twice the spreads), from which no shift fits
    clearly better. The medoid: the demonstration whose goals agree best (cosine, best shift) with the others'.

    Parameters
    ----------
    F : sequence of Features
        The demonstrations (same joints and segment count).

    Returns
    -------
    list of Features
        Each in the shift (:meth:`~tfs.trainer.features.Features.shifted`) most similar to the medoid.
    """
    K = F[0].n_segments
    unit = [np.array([f.shifted(j).G.ravel() / max(float(np.linalg.norm(f.G)), 1e-9) for j in range(K)]) for f in F]
    agree = np.array([[float(np.max(u @ v[0])) for v in unit] for u in unit])
    anchor = unit[int(np.argmax(agree.sum(axis=0)))][0]
    return [f.shifted(int(np.argmax(u @ anchor))) for f, u in zip(F, unit)]


def reference_from_features(correct: Sequence[Features], incorrect: Sequence[Features] = (), *, name: str,
                            settings: TrainerSettings = DEFAULT_TRAINER, provenance: dict | None = None) -> Reference:
    """The reference of already fitted features (what :func:`make_reference` does after cutting and fitting).

    Parameters
    ----------
    correct : sequence of Features
        Correct demonstrations, same joints and segment count (at least one).
    incorrect : sequence of Features
        Incorrect executions (a direction is learned with at least two of each).
    name : str
        The exercise.
    settings : TrainerSettings
        The representation the features were fitted with, and the learner's l2.
    provenance : dict, optional
        Sources and notes stored with the reference.

    Returns
    -------
    Reference
    """
    F = list(correct)
    if not F:
        raise TrainerError("a reference needs at least one correct demonstration")
    names, n_segments = F[0].joint_names, F[0].n_segments
    floors = dict(SPREAD_FLOORS, heading=HEADING_FLOOR)

    def stats(FF):
        """Mean and floored spread per feature group of the features ``FF`` (read-only)."""
        V = [f.vector(settings) for f in FF]
        mean = {g: np.mean([v[g] for v in V], axis=0) for g in floors}
        spread = {g: np.maximum(np.std([v[g] for v in V], axis=0), floors[g]) for g in floors}
        for g in floors:
            mean[g].setflags(write=False)
            spread[g].setflags(write=False)
        return mean, spread

    # closed cycle: the net displacement over all segments is small against the largest segment's
    ratios = [np.linalg.norm(f.G.sum(axis=0)) / max(float(np.max(np.linalg.norm(f.G, axis=1))), 1e-9) for f in F]
    cyclic = bool(n_segments >= 2 and float(np.median(ratios)) < CYCLIC_RATIO)
    def aligned(FF):
        """The reference of ``FF``, for a closed cycle after aligning ``FF`` to it (3 rounds); and ``FF``."""
        mean, spread = stats(FF)
        r = Reference(name=str(name), joint_names=tuple(names), n_segments=int(n_segments), mean=mean,
                      spread=spread, trajectory=np.mean([f.trajectory for f in FF], axis=0), n_demos=len(FF),
                      settings=settings, cyclic=cyclic, provenance=dict(provenance or {}))
        prev = FF
        for _ in range(3 if cyclic else 0):
            A = [r.align(f) for f in FF]
            if [a.shift for a in A] == [f.shift for f in prev]:
                break
            prev = A
            mean, spread = stats(A)
            r = replace(r, mean=mean, spread=spread, trajectory=np.mean([f.trajectory for f in A], axis=0))
        return r, FF

    ref, F0 = aligned(F)
    if cyclic:
        # started from either end: a plain mean that kept under MIXTURE_RATIO of the way is a mixture of both
        if np.linalg.norm(ref.mean["amplitude"]) < MIXTURE_RATIO * np.median([np.linalg.norm(f.G) for f in F]):
            ref, F0 = aligned(_direction_aligned(F))
        F = [ref.align(f) for f in F0]
    Fi = [ref.align(f) for f in incorrect]
    if len(Fi) >= 2 and len(F) >= 2:
        Zc = np.array([_design(ref, ref.z(f)) for f in F])
        Zi = np.array([_design(ref, ref.z(f)) for f in Fi])
        X = np.vstack([Zc, Zi])
        y = np.concatenate([np.zeros(len(Zc)), np.ones(len(Zi))])
        w = fit_logistic(X, y, settings.l2).weights
        sc, si = float(np.median(Zc @ w)), float(np.median(Zi @ w))
        s_half = 0.5 * (sc + si)
        if s_half > 0:
            ref = replace(ref, direction=w, s_half=s_half, n_incorrect=len(Fi))
    return ref
