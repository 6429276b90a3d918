"""Benchmark: batches and campaigns on a dask.distributed LocalCluster against a plain loop (bench/README.md).

Everything runs through the ``tfs`` command line, in a fresh interpreter each time, and the timings are read from
the summaries it writes (``_batch-COMMAND.json``: the batch's wall time, the cluster's start-up apart, and per
task its wall and CPU time).

1. A subset of the arm benchmark set (every ``--every``-th file of :func:`tfs.datasets.arm_recording_files`, so
   both datasets are in it) fitted by ``tfs fit FILES... -o MODELS/``: ``--serial`` (a plain loop), then on a
   LocalCluster with ``--workers 1`` and ``--workers 2``: wall times, the speed-up, whether the three give the
   same bytes, ``cores_obtained`` (the tasks' CPU seconds over the wall time: how much of the machine the batch
   got), and the per-task overhead: (wall - the tasks' own time) / tasks, in the loop (the client's writes) and on
   1 worker (the client's writes and the scheduler's round trip); their difference is the scheduler's.
2. ``tfs campaign`` of ``--pushes`` runs on the default model (the bundled default recording fitted by
   ``tfs fit``) with ``--workers 2``: wall time, runs per second per worker.

Usage::

    python bench/batch.py [--json] [--data ../shared/data] [--every 18] [--pushes 200]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data"


def _tfs(*argv) -> tuple[int, float]:
    """``python -m tfs.app.main ARGV`` in a fresh interpreter: exit status and wall time [s] (progress to stderr)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    code = subprocess.run([sys.executable, "-m", "tfs.app.main", *map(str, argv)], env=env,
                          stdout=subprocess.DEVNULL).returncode
    return code, time.perf_counter() - t0


def _summary(folder: Path, command: str) -> dict:
    return json.loads((folder / f"_batch-{command}.json").read_text())


def _same_outputs(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.glob("*.json") if not p.name.startswith("_"))
    return bool(names) and names == sorted(p.name for p in b.glob("*.json") if not p.name.startswith("_")) and all(
        (a / n).read_bytes() == (b / n).read_bytes() for n in names)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; one JSON object on stdout.

    Parameters
    ----------
    argv : list of str, optional
        The arguments.

    Returns
    -------
    int
        The exit status.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="folder with ue-adl/ and ui-prmd/")
    ap.add_argument("--json", action="store_true", help="print the JSON object on one line")
    ap.add_argument("--every", type=int, default=18, help="every N-th file of the arm benchmark set (1: all)")
    ap.add_argument("--pushes", type=int, default=200, help="runs of the campaign (0: none)")
    args = ap.parse_args(argv)

    from tfs import __version__
    from tfs.datasets import arm_recording_files, bundled

    all_files = arm_recording_files(args.data)
    files = all_files[:: args.every]
    if not files:
        print(f"bench/batch.py: no recordings under {args.data}; pass --data DIR", file=sys.stderr)
        return 2
    out: dict = {"tfs_version": __version__, "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg(),
                 "arm_set_files": len(all_files), "fit_subset": {"every": args.every, "files": len(files)}}
    tmp = Path(tempfile.mkdtemp(prefix="tfs-bench-batch-"))

    # 1. the fits: plain loop, 1 worker, 2 workers
    fit: dict = {}
    for label, where in (("loop", ["--serial"]), ("1", ["--workers", "1"]), ("2", ["--workers", "2"])):
        folder = tmp / f"fit-{label}"
        code, wall_cli = _tfs("fit", *files, "-o", f"{folder}{os.sep}", "--force", *where)
        s = _summary(folder, "fit")
        ok = [r for r in s["rows"] if r["status"] == "ok"]
        task = sum(r["task_s"] for r in ok)
        cpu = sum(r["task_cpu_s"] for r in ok)
        fit[label] = {"exit_status": code, "wall_s": s["wall_s"], "wall_s_command": wall_cli, "ok": len(ok),
                      "failed": [f"{r['input']}: {r['error']}" for r in s["rows"] if r["status"] != "ok"][:5],
                      "task_s_sum": task, "task_cpu_s_sum": cpu, "cores_obtained": cpu / s["wall_s"],
                      "non_task_ms_per_task": 1e3 * (s["wall_s"] - task / int(s["workers"])) / len(files)}
    loop_rows = _summary(tmp / "fit-loop", "fit")["rows"]
    sizes = [(tmp / "fit-loop" / Path(r["output"]).name).stat().st_size for r in loop_rows if r["status"] == "ok"]
    out["fit"] = {
        **fit, "speedup_2_vs_1_workers": fit["1"]["wall_s"] / fit["2"]["wall_s"],
        "speedup_2_workers_vs_loop": fit["loop"]["wall_s"] / fit["2"]["wall_s"],
        "scheduler_overhead_ms_per_task": fit["1"]["non_task_ms_per_task"] - fit["loop"]["non_task_ms_per_task"],
        "task_cpu_s_mean_loop": fit["loop"]["task_cpu_s_sum"] / max(1, fit["loop"]["ok"]),
        "task_cpu_s_max_loop": max(r["task_cpu_s"] for r in loop_rows if r["status"] == "ok"),
        "identical_bytes_loop_1_2_workers": _same_outputs(tmp / "fit-loop", tmp / "fit-1")
        and _same_outputs(tmp / "fit-loop", tmp / "fit-2"),
        "bytes_from_worker_per_task_mean": sum(sizes) / len(sizes),
        "input_bytes_per_task_mean": sum(f.stat().st_size for f in files) / len(files)}

    # 2. the campaign on the default model, 2 workers
    if args.pushes:
        model = tmp / "default.json"
        _tfs("fit", bundled(), "-o", model)
        code, wall_cli = _tfs("campaign", model, "--pushes", args.pushes, "--seed", 0, "-o", tmp / "campaign",
                              "--workers", 2)
        s = _summary(tmp / "campaign", "campaign")
        stats = json.loads((tmp / "campaign" / "campaign.json").read_text())["stats"]
        rows = [r for r in s["rows"] if r.get("task_s") is not None]
        cpu = sum(r["task_cpu_s"] for r in rows)
        out["campaign"] = {"pushes": args.pushes, "workers": 2, "exit_status": code, "wall_s": s["wall_s"],
                           "wall_s_command": wall_cli, "runs_per_s": len(rows) / s["wall_s"],
                           "runs_per_s_per_worker": len(rows) / s["wall_s"] / 2,
                           "task_s_mean": sum(r["task_s"] for r in rows) / len(rows),
                           "task_s_max": max(r["task_s"] for r in rows), "task_cpu_s_mean": cpu / len(rows),
                           "cores_obtained": cpu / s["wall_s"], "stats": stats}
    out["load_average_at_end"] = os.getloadavg()
    out["work_folder"] = str(tmp)
    print(json.dumps(out, indent=None if args.json else 1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
