r"""What a reference learns about its own reliability from held-out executions (:func:`held_out`,
:func:`calibrate`).

A score is only as good as its behaviour on people the reference never saw. Given the correct and incorrect
executions it is built from, grouped by person (subject), every group is left out in turn: a reference of the
others scores the left-out group's executions. From these held-out numbers the reference learns

- the **probability that an execution is incorrect** (:func:`fit_probability`): a one-variable logistic
  regression (Platt scaling) of the held-out label on :math:`x = s / s_{half}` (the learned deviation in units
  of the boundary, the number the 0-100 score maps),

  .. math:: P(\text{incorrect} \mid x) = \sigma(a x + b) ;

- the **acceptance** ("none of these"): per group of :data:`tfs.trainer.recognition.MATCH_GROUPS` (start
  posture, heading), the :data:`ACCEPT_QUANTILE` quantile of the held-out RMS z
  (:func:`tfs.trainer.recognition.match_z`) of the exercise's executions, correct or incorrect. A recording
  beyond it in any group is not this exercise.

The reliability of the probability is measured by :func:`expected_calibration_error` and
:func:`reliability_curve` on held-out folds (``bench/trainer.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .logistic import fit_logistic
from .recognition import MATCH_GROUPS, match_z, recognition_distance
from .reference import Reference, learned_deviation, reference_from_features
from .settings import DEFAULT_TRAINER, TrainerSettings

__all__ = ["HeldOut", "PROBABILITY_L2", "MIN_FOLDS", "ACCEPT_QUANTILE", "folds", "held_out", "fit_probability", "probability_incorrect",
           "calibrate", "expected_calibration_error", "reliability_curve", "roc_auc"]

PROBABILITY_L2 = 1e-2
"""Ridge on the slope of the probability's logistic regression (one variable: only keeps it finite when the
held-out executions separate completely)."""

ACCEPT_QUANTILE = 0.99
"""Quantile of the held-out match z-scores that a reference accepts (one execution of the exercise by a new
person in a hundred is refused as "none of these")."""

MIN_FOLDS = 3
"""With fewer groups (persons) than this, the executions are split into this many folds by index instead."""


@dataclass(frozen=True, kw_only=True, eq=False)
class HeldOut:
    """Numbers of executions scored by references that did not see their group (:func:`held_out`).

    Parameters
    ----------
    x : ndarray, shape (n,)
        :math:`s / s_{half}` (NaN where the fold's reference learned no direction).
    distance : ndarray, shape (n,)
        Recognition distance to the fold's reference.
    match : ndarray, shape (n, len(MATCH_GROUPS))
        :func:`tfs.trainer.recognition.match_z` against the fold's reference, per group.
    incorrect : ndarray of bool, shape (n,)
        The label.
    group : ndarray of object, shape (n,)
        The left-out group of each execution.
    """

    x: np.ndarray
    distance: np.ndarray
    match: np.ndarray
    incorrect: np.ndarray
    group: np.ndarray


def folds(groups: Sequence) -> list[np.ndarray]:
    """Leave-one-group-out masks over ``groups`` (or :data:`MIN_FOLDS` folds by index with fewer groups).

    Parameters
    ----------
    groups : sequence
        One label per item (e.g. the subject of each execution).

    Returns
    -------
    list of ndarray of bool
        One mask of the held-out items per fold.
    """
    g = np.asarray(list(groups), dtype=object)
    labels = list(dict.fromkeys(g.tolist()))
    if len(labels) >= MIN_FOLDS:
        return [g == lab for lab in labels]
    idx = np.arange(g.size)
    return [idx % MIN_FOLDS == k for k in range(MIN_FOLDS) if np.any(idx % MIN_FOLDS == k)]


def held_out(correct: Sequence, incorrect: Sequence, groups_correct: Sequence, groups_incorrect: Sequence, *,
             name: str = "exercise", settings: TrainerSettings = DEFAULT_TRAINER) -> HeldOut:
    """Score every execution with a reference built without its group (:func:`folds`).

    Parameters
    ----------
    correct : sequence of Features
        Correct executions (same joints and segment count).
    incorrect : sequence of Features
        Incorrect executions.
    groups_correct : sequence
        The group (person) of each correct execution.
    groups_incorrect : sequence
        The group of each incorrect execution.
    name : str
        The exercise.
    settings : TrainerSettings
        The representation and the learner's l2.

    Returns
    -------
    HeldOut
    """
    F = list(correct) + list(incorrect)
    y = np.array([False] * len(correct) + [True] * len(incorrect))
    g = np.array(list(groups_correct) + list(groups_incorrect), dtype=object)
    x = np.full(len(F), np.nan)
    d = np.full(len(F), np.nan)
    mz = np.full((len(F), len(MATCH_GROUPS)), np.nan)
    for mask in folds(g):
        train_c = [f for f, m, lab in zip(F, mask, y) if not m and not lab]
        train_i = [f for f, m, lab in zip(F, mask, y) if not m and lab]
        if not train_c:
            continue
        ref = reference_from_features(train_c, train_i, name=name, settings=settings)
        for j in np.flatnonzero(mask):
            a = ref.align(F[j])
            d[j] = recognition_distance(ref, a)
            mz[j] = [match_z(ref, a)[g] for g in MATCH_GROUPS]
            if ref.direction is not None:
                x[j] = learned_deviation(ref, a) / ref.s_half
    return HeldOut(x=x, distance=d, match=mz, incorrect=y, group=g)


def fit_probability(x, incorrect) -> tuple[float, float] | None:
    """Platt scaling: (a, b) of :math:`P(\\text{incorrect}) = \\sigma(a x + b)` fitted on held-out ``x``.

    Parameters
    ----------
    x : array_like, shape (n,)
        Held-out :math:`s / s_{half}` (NaN entries are left out).
    incorrect : array_like of bool, shape (n,)
        The labels.

    Returns
    -------
    tuple of float or None
        (a, b); None without at least two finite values of each label.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(incorrect, dtype=bool)
    ok = np.isfinite(x)
    if np.sum(ok & y) < 2 or np.sum(ok & ~y) < 2:
        return None
    fit = fit_logistic(x[ok, None], y[ok].astype(float), PROBABILITY_L2)
    return float(fit.weights[0]), float(fit.intercept)


def probability_incorrect(ref: Reference, x: float) -> float | None:
    """The calibrated probability that an execution with :math:`s / s_{half} = x` is incorrect.

    Parameters
    ----------
    ref : Reference
        Its ``probability`` (a, b).
    x : float
        :math:`s / s_{half}`.

    Returns
    -------
    float or None
        None when the reference holds no calibration.
    """
    if ref.probability is None:
        return None
    a, b = ref.probability
    return float(0.5 * (1.0 + math.tanh(0.5 * (a * x + b))))


def calibrate(ref: Reference, held: HeldOut) -> Reference:
    """``ref`` with its probability (:func:`fit_probability`) and acceptance (module docstring).

    Parameters
    ----------
    ref : Reference
        Built from all the executions of ``held``.
    held : HeldOut
        :func:`held_out` of the same executions and settings.

    Returns
    -------
    Reference
    """
    prob = fit_probability(held.x, held.incorrect) if ref.direction is not None else None
    ok = np.all(np.isfinite(held.match), axis=1)
    accept = None
    if np.any(ok):
        accept = {g: float(np.quantile(held.match[ok, k], ACCEPT_QUANTILE)) for k, g in enumerate(MATCH_GROUPS)}
    return replace(ref, probability=prob, accept=accept)


def expected_calibration_error(p, incorrect, *, n_bins: int = 10) -> float:
    """Expected calibration error: the mean over equal-width bins of :math:`|\\bar p - \\text{fraction incorrect}|`,
    weighted by the bin's share of the executions.

    Parameters
    ----------
    p : array_like, shape (n,)
        Predicted probabilities of being incorrect.
    incorrect : array_like of bool, shape (n,)
        The labels.
    n_bins : int
        Equal-width bins over [0, 1].

    Returns
    -------
    float
    """
    curve = reliability_curve(p, incorrect, n_bins=n_bins)
    n = sum(c["n"] for c in curve)
    return float(sum(c["n"] * abs(c["mean_p"] - c["fraction_incorrect"]) for c in curve) / max(n, 1))


def reliability_curve(p, incorrect, *, n_bins: int = 10) -> list[dict]:
    """The calibration curve: per non-empty bin of predicted probability, its mean and the observed fraction.

    Parameters
    ----------
    p : array_like, shape (n,)
        Predicted probabilities of being incorrect.
    incorrect : array_like of bool, shape (n,)
        The labels.
    n_bins : int
        Equal-width bins over [0, 1].

    Returns
    -------
    list of dict
        ``{"lo", "hi", "mean_p", "fraction_incorrect", "n"}`` per non-empty bin.
    """
    p = np.asarray(p, dtype=float)
    y = np.asarray(incorrect, dtype=bool)
    k = np.minimum((p * n_bins).astype(int), n_bins - 1)
    return [{"lo": b / n_bins, "hi": (b + 1) / n_bins, "mean_p": float(p[k == b].mean()),
             "fraction_incorrect": float(y[k == b].mean()), "n": int(np.sum(k == b))}
            for b in range(n_bins) if np.any(k == b)]


def roc_auc(deviation, incorrect) -> float:
    """ROC AUC: P(deviation of an incorrect > that of a correct execution), ties count half.

    Parameters
    ----------
    deviation : array_like, shape (n,)
        Higher = worse.
    incorrect : array_like of bool, shape (n,)
        The labels (both present).

    Returns
    -------
    float
        NaN without both labels.
    """
    v = np.asarray(deviation, dtype=float)
    y = np.asarray(incorrect, dtype=bool)
    pos, neg = v[y], v[~y]
    if not pos.size or not neg.size:
        return float("nan")
    return float(np.mean(pos[:, None] > neg[None, :]) + 0.5 * np.mean(pos[:, None] == neg[None, :]))
