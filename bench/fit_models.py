"""Benchmark: fit and replay a movement model for every arm recording of the benchmark set.

For each recording (all UE-ADL trials, every UI-PRMD Vicon m07-m10 file, correct and incorrect; see
:func:`tfs.datasets.iter_arm_recordings`): fit :func:`tfs.model.fit_model`, replay it with the original timing,
unperturbed, at the recording's rate (stepper substepped to >= 400 Hz), and take per DOF the RMSE / the DOF's
range of motion in that recording. DOFs that do not move (range 0, e.g. ``m10_s05_e01``) have no relative
error; they are counted as ``no_motion`` and must replay exactly (RMSE 0).

The same recordings are fitted with movement_primitives' DMP (``movement_primitives.dmp.DMP``, 20 weights
per DOF, start and goal the recorded ones, open-loop rollout on the recording's grid) for comparison.

Usage::

    python bench/fit_models.py [--data /work/shared/data] [--json] [--no-dmp] [--limit N] [--jobs N]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from tfs.datasets import arm_recording_files, load_arm_recording
from tfs.model import fit_model
from tfs.recording import RecordingError
from tfs.replay import relative_rmse, replay

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _stats(values: list) -> dict:
    a = np.asarray(values, dtype=float) * 100.0
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "median_pct": float(np.median(a)), "p95_pct": float(np.percentile(a, 95)),
            "worst_pct": float(a.max())}


def _dmp_errors(rec) -> np.ndarray:
    from movement_primitives.dmp import DMP

    Q = rec.angles_rad
    T = Q.shape[0]
    dt = 1.0 / rec.rate_hz
    t = np.arange(T) * dt
    dmp = DMP(n_dims=Q.shape[1], execution_time=float(t[-1]), dt=dt, n_weights_per_dim=20)
    dmp.imitate(t, Q)
    dmp.configure(start_y=Q[0], goal_y=Q[-1])
    _, Y = dmp.open_loop()
    Y = np.asarray(Y)
    if Y.shape[0] < T:  # pad with the last value if the rollout is one step short
        Y = np.vstack([Y, np.repeat(Y[-1:], T - Y.shape[0], axis=0)])
    return relative_rmse(Q, Y[:T])


def _ours(path: Path) -> dict:
    """Fit and replay one recording (in a worker process): per-DOF relative errors, or the failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            rec = load_arm_recording(path)
        except RecordingError as exc:  # m10_s05_e09_angles_inc holds a single frame
            return {"skipped": str(exc)}
        t0 = time.perf_counter()
        try:
            model = fit_model(rec)
            plan = replay(model)
        except Exception as exc:  # noqa: BLE001 - a benchmark records every failure
            return {"failure": f"{type(exc).__name__}: {exc}", "time_s": time.perf_counter() - t0}
        dt = time.perf_counter() - t0
        err = relative_rmse(rec.angles_rad, plan.theta)
        still = np.abs(plan.theta - rec.angles_rad).max(axis=0)
    return {"names": list(rec.joint_names), "err": err.tolist(), "still": still.tolist(), "time_s": dt}


def _theirs(path: Path) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            rec = load_arm_recording(path)
        except RecordingError as exc:
            return {"skipped": str(exc)}
        try:
            return {"err": _dmp_errors(rec).tolist()}
        except Exception as exc:  # noqa: BLE001
            return {"failure": str(exc)}


def _pool_map(fn, items, jobs: int):
    if jobs <= 1:
        return [fn(x) for x in items]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=jobs) as ex:
        return list(ex.map(fn, items, chunksize=4))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="folder with ue-adl/ and ui-prmd/")
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--no-dmp", action="store_true", help="skip the movement_primitives comparison")
    ap.add_argument("--limit", type=int, default=0, help="only the first N recordings (0: all)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes (default: the number of CPUs; 1: in this process)")
    args = ap.parse_args(argv)
    root = Path(args.data)
    files = arm_recording_files(root)
    if args.limit:
        files = files[: args.limit]
    if not files:
        print(f"bench/fit_models.py: no recordings under {root} (need ue-adl/ and ui-prmd/); pass --data DIR",
              file=sys.stderr)
        return 2
    _ours(files[0])  # compiles the stepper into the cache once (a one-off), so the workers only load it
    t0 = time.perf_counter()
    results = _pool_map(_ours, files, args.jobs)
    wall = time.perf_counter() - t0

    ours: dict[str, list] = {}
    failures, no_motion, worst = [], [], []
    skipped = [r["skipped"] for r in results if "skipped" in r]  # the loader's message names the file
    for f, res in zip(files, results):
        rel = f.relative_to(root).as_posix()
        ds = rel.split("/")[0]
        if "skipped" in res:
            continue
        if "failure" in res:
            failures.append(f"{rel}: {res['failure']}")
            continue
        for name, e, still in zip(res["names"], res["err"], res["still"]):
            if np.isnan(e):
                no_motion.append(f"{rel}:{name} (max |error| {still:.3g} rad)")
                continue
            ours.setdefault(ds, []).append(float(e))
            worst.append((float(e), f"{rel}:{name}"))
    all_ours = [e for v in ours.values() for e in v]
    result = {
        "recordings": len(files) - len(skipped),
        "skipped_files": skipped,
        "dof_trials": len(all_ours),
        "ours": {**_stats(all_ours), "per_dataset": {k: _stats(v) for k, v in sorted(ours.items())}},
        "failures": failures,
        "no_motion_dofs": no_motion,
        "total_time_s": wall,
        "jobs": args.jobs,
        "cpu_time_s": float(sum(r.get("time_s", 0.0) for r in results)),
        "worst_10": [f"{e * 100:.3f}% {name}" for e, name in sorted(worst)[-10:]],
    }
    if not args.no_dmp:
        t1 = time.perf_counter()
        theirs_res = _pool_map(_theirs, files, args.jobs)
        theirs: dict[str, list] = {}
        dmp_fail = []
        for f, res in zip(files, theirs_res):
            rel = f.relative_to(root).as_posix()
            if "skipped" in res:
                continue
            if "failure" in res:
                dmp_fail.append(f"{rel}: {res['failure']}")
                continue
            theirs.setdefault(rel.split("/")[0], []).extend(float(e) for e in res["err"] if not np.isnan(e))
        all_theirs = [e for v in theirs.values() for e in v]
        result["movement_primitives_dmp"] = {
            **_stats(all_theirs),
            "per_dataset": {k: _stats(v) for k, v in sorted(theirs.items())},
            "failures": dmp_fail,
            "total_time_s": time.perf_counter() - t1,
        }
    print(json.dumps(result, indent=None if args.json else 1))
    if not args.json and not args.no_dmp:
        mp = result["movement_primitives_dmp"]
        print("\nrelative RMSE / ROM      median      p95     worst", file=sys.stderr)
        for name, s in (("tfs (ours)", result["ours"]), ("movement_primitives DMP", mp)):
            print(f"{name:24s} {s['median_pct']:7.3f} % {s['p95_pct']:7.3f} % {s['worst_pct']:7.3f} %", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
