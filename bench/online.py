"""Benchmark: streaming learning (tfs.online) on every UE-ADL reach and drinking trial, against the batch fit.

Per recording (tasks F reach forward, A reach across, D drinking; both sides, every trial of ``--data``):

1. the recording streamed sample by sample through :class:`tfs.online.OnlineLearner` (lambda = ``--forgetting``,
   each segment re-based at its true goal), every push timed (wall and CPU);
2. the same with the provisional weights kept (``rebase=False``): what not knowing the goal costs;
3. the batch fit of the same recording (:func:`tfs.model.fit_model`, default settings: what ``tfs fit`` writes).

Every model is replayed at its rate (:func:`tfs.replay.replay`) and scored per DOF as RMSE / the DOF's range of
motion in the recording, the worst DOF of each recording; the online plan is also compared with the batch plan
(RMS distance, worst DOF, deg). The error while learning is the RLS's a-priori position error over the run (RMS,
worst DOF, % of the range of motion so far, and deg). ``cuts_equal``: the online segment boundaries are the batch
ones.

Usage::

    python bench/online.py --json [--data ../shared/data] [--every N] [--forgetting 1.0] [--jobs 1] [--equivalent]
        [--rows ROWS.jsonl]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DEFAULT_DATA = ROOT.parent / "shared" / "data"
TASKS = ("F", "A", "D")


def _files(data: Path, every: int) -> list[Path]:
    files = sorted(p for p in (data / "ue-adl").glob("ADL*/ADL*angles.csv") if p.name[6] in TASKS)
    return files[::every]


def _worst_rel(plan, rec) -> float:
    n = min(plan.shape[0], rec.shape[0])
    rom = np.ptp(rec, axis=0)
    moving = rom > 0
    e = np.sqrt(np.mean((plan[:n] - rec[:n]) ** 2, axis=0))
    return float(100 * np.max(e[moving] / rom[moving]))


def one(path: str, forgetting: float, equivalent: bool = False) -> dict:
    """The three fits of one recording and their scores (module docstring); with ``equivalent`` also the batch fit
    with :func:`tfs.online.batch_equivalent` settings, and the online plan's distance from it."""
    from tfs.datasets import load_recording
    from tfs.model import fit_model
    from tfs.online import learn_online
    from tfs.replay import replay

    rec = load_recording(path)
    Q = rec.angles_rad
    out = {"file": Path(path).name, "samples": int(Q.shape[0])}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c0 = time.process_time()
            run = learn_online(rec, forgetting=forgetting, force=True)
            cpu = time.process_time() - c0
            kept = learn_online(rec, forgetting=forgetting, rebase=False, force=True)
            batch = fit_model(rec, force=True)
            if equivalent:
                from tfs.online import batch_equivalent

                same = replay(fit_model(rec, force=True, settings=batch_equivalent(run.model.fit))).theta
    except Exception as exc:  # noqa: BLE001 - a failure is a result
        return {**out, "error": f"{type(exc).__name__}: {exc}"}
    p_on, p_b, p_kept = (replay(m).theta for m in (run.model, batch, kept.model))
    n = min(p_on.shape[0], p_b.shape[0])
    err = np.array(run.learner.errors_rad)
    lo, hi = np.minimum.accumulate(Q, axis=0), np.maximum.accumulate(Q, axis=0)
    rom_so_far = np.maximum(hi[:err.shape[0]] - lo[:err.shape[0]], np.radians(1.0))
    out.update({
        "segments_online": len(run.model.segments), "segments_batch": len(batch.segments),
        "cuts_equal": [s.t_start_s for s in run.model.segments] == [s.t_start_s for s in batch.segments],
        "online_pct": _worst_rel(p_on, Q), "batch_pct": _worst_rel(p_b, Q), "provisional_kept_pct": _worst_rel(p_kept, Q),
        "online_vs_batch_deg": float(np.degrees(np.max(np.sqrt(np.mean((p_on[:n] - p_b[:n]) ** 2, axis=0))))),
        "learning_pct": float(100 * np.max(np.sqrt(np.mean((err / rom_so_far) ** 2, axis=0)))),
        "learning_deg": float(np.degrees(np.max(np.sqrt(np.mean(err ** 2, axis=0))))),
        "us_per_sample_wall": run.cost_per_sample_us, "us_per_sample_cpu": 1e6 * cpu / Q.shape[0],
        "slowest_push_ms": float(1e3 * run.push_s.max()),
        "median_push_us": float(1e6 * np.median(run.push_s)),
    })
    if equivalent:
        out["online_vs_equivalent_deg"] = float(np.degrees(np.max(np.sqrt(np.mean((p_on[:n] - same[:n]) ** 2,
                                                                                  axis=0)))))
    return out


def _stats(values) -> dict:
    a = np.asarray([v for v in values if v == v], dtype=float)
    if a.size == 0:
        return {}
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; one JSON object on stdout.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON object (always printed; kept for symmetry)")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--every", type=int, default=1, help="every N-th recording of the set")
    ap.add_argument("--forgetting", type=float, default=1.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--rows", type=Path, default=None, help="append each recording's row to this JSON-lines file")
    ap.add_argument("--equivalent", action="store_true",
                    help="also fit with tfs.online.batch_equivalent settings (key online_vs_equivalent_deg)")
    args = ap.parse_args(argv)
    files = _files(args.data, args.every)
    if not files:
        print(f"no UE-ADL reach or drinking trial under {args.data}/ue-adl", file=sys.stderr)
        return 1
    from tfs import __version__

    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for i, r in enumerate(pool.map(one, map(str, files), [args.forgetting] * len(files),
                                              [args.equivalent] * len(files))):
            rows.append(r)
            if args.rows is not None:
                with open(args.rows, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps(r) + "\n")
            print(f"\r{i + 1}/{len(files)} {r['file']}", end="", file=sys.stderr)
    print(file=sys.stderr)
    ok = [r for r in rows if "error" not in r]
    keys = ("online_pct", "batch_pct", "provisional_kept_pct", "online_vs_batch_deg", "learning_pct", "learning_deg",
            "us_per_sample_wall", "us_per_sample_cpu", "slowest_push_ms", "median_push_us")
    keys += ("online_vs_equivalent_deg",) if args.equivalent else ()
    result = {
        "recordings": len(files), "failures": [{"file": r["file"], "error": r["error"]} for r in rows if "error" in r],
        "forgetting": args.forgetting,
        "cuts_equal": sum(r["cuts_equal"] for r in ok),
        "segments_online_minus_batch": _stats([r["segments_online"] - r["segments_batch"] for r in ok]),
        **{k: _stats([r[k] for r in ok]) for k in keys},
        "per_task": {t: {k: _stats([r[k] for r in ok if r["file"][6] == t])
                         for k in ("online_pct", "batch_pct", "online_vs_batch_deg", "learning_pct")} for t in TASKS},
        "worst_5_online": sorted(ok, key=lambda r: -r["online_pct"])[:5],
        "wall_s": time.perf_counter() - t0, "jobs": args.jobs,
        "tfs_version": __version__, "python": platform.python_version(), "machine": platform.machine(),
    }
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
