"""Benchmark of the Virtual Trainer (tfs.trainer) on the real datasets; prints one JSON object.

    python bench/trainer.py --json [--data /work/shared/data]

UI-PRMD Vicon m07-m10, leave-one-subject-out: for each held-out subject the reference (mean, spread and learned
direction) is built from the other subjects' correct and incorrect executions only; the held-out subject's
executions are scored. References are over :data:`tfs.datasets.UI_PRMD_TRAINER_JOINTS` (the four arm DOFs and
the thorax); ``arm_only`` repeats the AUCs and the recognition with the four arm DOFs of the same recordings
(same frames), so the difference is the thorax alone. Keys:

- ``auc_weight_space[mXX]``: ROC AUC correct vs incorrect of the score's deviation s (learned direction);
- ``auc_weight_space_calibrated[mXX]``: the same for s / s_half (s in units of each fold's learned boundary);
- ``auc_score[mXX]``: the same for the 0-100 score of :func:`tfs.trainer.compare` (what a user sees);
- ``auc_weight_space_unsupervised[mXX]``: the same for the unsupervised deviation D (correct demos only);
- ``auc_trajectory_baseline[mXX]``: joint-angle RMSE to the nearest correct execution of the other subjects after
  time normalisation (:func:`tfs.trainer.trajectory_rmse`);
- ``auc_trajectory_learned[mXX]``: the learned baseline in trajectory space (:func:`learned_trajectory_scorer`):
  the trainer's learner on sampled joint angles instead of weights (same cuts, alignment, z-scoring, l2), so the
  two differ only in the representation;
- ``rejected[mXX]``: executions refused with a message (too short for the reference's segments), not scored;
- ``recognition_accuracy_ui_prmd``: nearest of the four exercise references (other subjects' correct executions) by
  :func:`tfs.trainer.recognition_distance`, over all held-out executions (correct and incorrect);
- ``recognition_accuracy_ue_adl``: UE-ADL task (F, A, D, C), references per task and side from the other
  participants, leave-one-participant-out.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

from tfs import trainer as T
from tfs.datasets import UI_PRMD_TRAINER_JOINTS, load_ue_adl, load_ui_prmd
from tfs.recording import ARM_DOFS_RIGHT

MOVEMENTS = ("m07", "m08", "m09", "m10")
JOINTS = UI_PRMD_TRAINER_JOINTS["R"]


def auc(pos, neg) -> float:
    """P(deviation of an incorrect > that of a correct execution), ties count half."""
    pos, neg = np.asarray(pos, float), np.asarray(neg, float)
    return float(np.mean(pos[:, None] > neg[None, :]) + 0.5 * np.mean(pos[:, None] == neg[None, :]))


def load_prmd(root: Path):
    recs = []
    for folder in ("Segmented Movements", "Incorrect Segmented Movements"):
        for m in MOVEMENTS:
            for f in sorted((root / "ui-prmd" / folder / "Vicon" / "Angles").glob(f"{m}_*angles*.txt.gz")):
                try:
                    recs.append(load_ui_prmd(f, joints=JOINTS))
                except ValueError:
                    continue  # m10_s05_e09_inc holds a single frame
    return recs


def moves(r) -> bool:
    """Not a recording without movement (m10_s05_e01: constant angles), which no reference can learn from."""
    return float(np.ptp(r.angles_rad)) > 0


_FEATURES: dict = {}


def cached_features(r, n_segments: int, joints) -> T.Features:
    """:func:`tfs.trainer.features` once per recording, segment count and joints (a recording is scored in one
    fold and trains the learned trajectory baseline in the four others); a refusal is kept and raised again."""
    key = (id(r), n_segments, tuple(joints))
    if key not in _FEATURES:
        try:
            _FEATURES[key] = T.features(r, n_segments, joint_names=joints)
        except T.TrainerError as exc:
            _FEATURES[key] = exc
    got = _FEATURES[key]
    if isinstance(got, T.TrainerError):
        raise got
    return got


TRAJECTORY_SAMPLES = 21
"""Samples per segment and DOF of the learned trajectory-space baseline (about the 20 weights of weight space)."""


def _trajectory_vector(f: T.Features) -> np.ndarray:
    """Angles on normalised time per segment (TRAJECTORY_SAMPLES each) [rad], then log durations."""
    k = np.linspace(0, f.trajectory.shape[1] - 1, TRAJECTORY_SAMPLES).round().astype(int)
    return np.concatenate([f.trajectory[:, k, :].ravel(), np.log(f.duration_s)])


def learned_trajectory_scorer(ref: T.Reference, correct, incorrect):
    """The learned baseline in trajectory space: the trainer's learner (same cuts, cyclic alignment, z-scores
    against the correct demonstrations, sign-free RMS z per segment and DOF, logistic regression with the same
    l2) on the sampled joint angles instead of the primitives' weights. Returns f -> deviation."""
    K, D = ref.n_segments, len(ref.joint_names)
    n_angles = K * TRAJECTORY_SAMPLES * D

    def feats(recs):
        out = []
        for r in recs:
            try:
                out.append(_trajectory_vector(ref.align(cached_features(r, K, ref.joint_names))))
            except T.TrainerError:
                continue
        return np.array(out)

    Vc, Vi = feats(correct), feats(incorrect)
    floor = np.concatenate([np.full(n_angles, T.SPREAD_FLOORS["start"]), np.full(K, T.SPREAD_FLOORS["timing"])])
    mean, spread = Vc.mean(axis=0), np.maximum(Vc.std(axis=0), floor)

    def design(v):
        z = (v - mean) / spread
        rms = np.sqrt(np.mean(z[:n_angles].reshape(K, TRAJECTORY_SAMPLES, D) ** 2, axis=1)).ravel()
        return np.concatenate([z, rms])

    X = np.array([design(v) for v in np.vstack([Vc, Vi])])
    y = np.concatenate([np.zeros(len(Vc)), np.ones(len(Vi))])
    w = T.fit_logistic(X, y, ref.settings.l2).weights
    return lambda f: float(design(_trajectory_vector(f)) @ w)


def ui_prmd(recs, joints) -> dict:
    out = {"auc_weight_space": {}, "auc_weight_space_calibrated": {}, "auc_score": {}, "auc_weight_space_unsupervised": {}, "auc_trajectory_baseline": {},
           "auc_trajectory_learned": {}, "rejected": {}, "n_scored": {}}
    subjects = sorted({r.info.subject for r in recs})
    recog_ok = recog_n = 0
    for m in MOVEMENTS:
        learned, calibrated, score, unsup, base, tlearned, cor, rejected = [], [], [], [], [], [], [], []
        for s in subjects:
            train = [r for r in recs if r.info.movement == m and r.info.subject != s]
            test = [r for r in recs if r.info.movement == m and r.info.subject == s]
            tc = [r for r in train if r.info.correct and moves(r)]
            ti = [r for r in train if not r.info.correct and moves(r)]
            ref = T.make_reference(tc, incorrect=ti, name=m, joint_names=joints)
            trajectory_deviation = learned_trajectory_scorer(ref, tc, ti)
            for r in test:
                try:
                    f = ref.align(cached_features(r, ref.n_segments, ref.joint_names))
                except T.TrainerError as exc:
                    rejected.append(f"{Path(r.source).name}: {str(exc).split(': ', 1)[-1][:80]}")
                    continue
                learned.append(T.learned_deviation(ref, f))
                calibrated.append(learned[-1] / ref.s_half)
                score.append(-T.score_features(ref, f).score)  # higher = worse, as the deviations
                unsup.append(T.unsupervised_deviation(ref, f))
                base.append(T.trajectory_rmse(r.select(joints), tc))
                tlearned.append(trajectory_deviation(f))
                cor.append(r.info.correct)
        cor = np.array(cor)
        for key, v in (("auc_weight_space", learned), ("auc_weight_space_calibrated", calibrated),
                       ("auc_score", score), ("auc_weight_space_unsupervised", unsup),
                       ("auc_trajectory_baseline", base), ("auc_trajectory_learned", tlearned)):
            v = np.array(v)
            out[key][m] = round(auc(v[~cor], v[cor]), 4)  # 4 places: 0.8996 must not print as 0.9
        out["rejected"][m] = rejected
        out["n_scored"][m] = {"correct": int(cor.sum()), "incorrect": int((~cor).sum())}
    # recognition: references from the other subjects' correct executions
    for s in subjects:
        refs = [T.make_reference([r for r in recs if r.info.movement == m and r.info.subject != s and r.info.correct
                                  and moves(r)], name=m, joint_names=joints) for m in MOVEMENTS]
        for r in recs:
            if r.info.subject != s or not moves(r):
                continue
            try:
                best = T.classify(r, refs).reference
            except T.TrainerError:
                best = None
            recog_n += 1
            recog_ok += int(best is not None and best.name == r.info.movement)
    out["recognition_accuracy_ui_prmd"] = round(recog_ok / recog_n, 3)
    out["recognition_n_ui_prmd"] = recog_n
    return out


def ue_adl(root: Path) -> dict:
    recs = [load_ue_adl(f) for f in sorted((root / "ue-adl").glob("ADL*/*angles.csv"))]
    parts = sorted({r.info.participant for r in recs})
    ok = n = 0
    confusion = defaultdict(int)
    for p in parts:
        refs = []
        for task in "FADC":
            for side in "RL":
                train = [r for r in recs if r.info.participant != p and r.info.task == task and r.info.side == side]
                if train:
                    refs.append(T.make_reference(train, name=task))
        for r in recs:
            if r.info.participant != p:
                continue
            try:
                guess = T.classify(r, refs).reference.name
            except T.TrainerError:
                guess = "?"
            n += 1
            ok += int(guess == r.info.task)
            confusion[f"{r.info.task}->{guess}"] += 1
    return {"recognition_accuracy_ue_adl": round(ok / n, 3), "recognition_n_ue_adl": n,
            "confusion_ue_adl": dict(sorted(confusion.items()))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared" / "data")
    ap.add_argument("--json", action="store_true", help="print one JSON object (default: also one)")
    args = ap.parse_args(argv)
    if not (args.data / "ui-prmd").is_dir() or not (args.data / "ue-adl").is_dir():
        print(f"bench/trainer.py: the datasets are not at {args.data} (need ui-prmd/ and ue-adl/); "
              "pass --data DIR", file=sys.stderr)
        return 2
    warnings.simplefilter("ignore")
    t0 = time.perf_counter()
    recs = load_prmd(args.data)
    out = {"joints": list(JOINTS), **ui_prmd(recs, JOINTS)}
    arm = ui_prmd(recs, ARM_DOFS_RIGHT)
    out["arm_only"] = {k: arm[k] for k in ("auc_weight_space", "auc_score", "auc_weight_space_unsupervised",
                                           "auc_trajectory_baseline", "auc_trajectory_learned",
                                           "recognition_accuracy_ui_prmd")}
    out.update(ue_adl(args.data))
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
