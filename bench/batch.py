"""Benchmark: batches and campaigns on a dask.distributed LocalCluster against a plain loop (bench/README.md).

1. A subset of the arm benchmark set (every ``--every``-th file of :func:`tfs.datasets.arm_recording_files`, so
   both datasets are in it) fitted as ``tfs fit DIR -o MODELS/`` does (:func:`tfs.app.batch.jobs.fit_job`
   through :func:`tfs.app.batch.engine.run_batch`): in a plain loop in this process, then on a LocalCluster with 1
   and with 2 worker processes (one thread each); wall times of the batch (the cluster's start-up apart), the
   speed-up, the per-task overhead of the scheduler against the loop, and whether the three give the same bytes;
   ``cores_obtained`` (the tasks' CPU seconds over the wall time) says how much of the machine the batch got.
2. The scheduler alone: ``--noop`` tasks that do nothing, on 1 worker and in the loop: the overhead per task.
3. A campaign of ``--pushes`` runs on the default model (the bundled default recording fitted as ``tfs fit``
   does) on the LocalCluster with 2 workers: wall time, runs per second per worker.

Usage::

    python bench/batch.py [--json] [--data ../shared/data] [--every 18] [--pushes 200] [--noop 400]
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def _noop(x):
    """A task that does nothing (the scheduler's own cost)."""
    return "", {"x": x}


def _fit_tasks(files, folder: Path):
    from tfs.app.batch.engine import Task, file_sha256, fingerprint
    from tfs.app.batch.inputs import output_paths

    settings = {"format": "auto", "joints": None, "unit": None, "rate_hz": None, "force": True,
                "proved_pieces": False}
    return [Task(str(p), o, fingerprint(file_sha256(p), settings), (str(p), settings), cost=p.stat().st_size)
            for p, o in zip(files, output_paths(files, folder))]


def _batch(tasks, job, runner, folder, command):
    from tfs.app.batch.engine import run_batch

    t0 = time.perf_counter()
    res = run_batch(tasks, job, runner=runner, folder=folder, command=command, progress=True)
    return time.perf_counter() - t0, res


def _cluster(n: int):
    import logging

    import distributed

    from tfs.app.batch.cluster import StepperPlugin, worker_plugin
    from tfs.params import PAPER

    t0 = time.perf_counter()
    cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                       silence_logs=logging.ERROR)
    client = distributed.Client(cluster)
    client.register_plugin(worker_plugin(distributed, StepperPlugin((PAPER.n_primitives,), robots=True)),
                           name="tfs-stepper")
    return cluster, client, time.perf_counter() - t0


def _same_outputs(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.glob("*.json") if not p.name.startswith("_"))
    return names == sorted(p.name for p in b.glob("*.json") if not p.name.startswith("_")) and all(
        (a / n).read_bytes() == (b / n).read_bytes() for n in names)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; one JSON object on stdout with ``--json``.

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
    ap.add_argument("--json", action="store_true", help="print one JSON object only")
    ap.add_argument("--every", type=int, default=18, help="every N-th file of the arm benchmark set (1: all)")
    ap.add_argument("--pushes", type=int, default=200, help="runs of the campaign (0: none)")
    ap.add_argument("--noop", type=int, default=400, help="no-op tasks for the scheduler's overhead")
    args = ap.parse_args(argv)

    from tfs import __version__
    from tfs.app.batch.cluster import DaskRunner, SerialRunner, StepperPlugin
    from tfs.app.batch.jobs import fit_job
    from tfs.datasets import arm_recording_files
    from tfs.params import PAPER

    all_files = arm_recording_files(args.data)
    files = all_files[:: args.every]
    if not files:
        print(f"bench/batch.py: no recordings under {args.data}; pass --data DIR", file=sys.stderr)
        return 2
    out: dict = {"tfs_version": __version__, "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg(),
                 "arm_set_files": len(all_files), "fit_subset": {"every": args.every, "files": len(files)}}
    tmp = Path(tempfile.mkdtemp(prefix="tfs-bench-batch-"))
    StepperPlugin((PAPER.n_primitives,), robots=True).setup()

    # 1. the fits: plain loop, 1 worker, 2 workers
    walls, results = {}, {}
    for label in ("loop", "1", "2"):
        folder = tmp / f"fit-{label}"
        folder.mkdir()
        tasks = _fit_tasks(files, folder)
        if label == "loop":
            walls[label], results[label] = _batch(tasks, fit_job, SerialRunner(), folder, "fit")
            continue
        cluster, client, startup = _cluster(int(label))
        try:
            walls[label], results[label] = _batch(tasks, fit_job, DaskRunner(client), folder, "fit")
        finally:
            client.close()
            cluster.close()
        out[f"cluster_startup_s_{label}_workers"] = startup
    rows = results["loop"].rows
    task_s = [r["task_s"] for r in rows if r["status"] == "ok"]
    cpu = {k: sum(r.get("task_cpu_s", 0.0) for r in res.rows) for k, res in results.items()}
    out["fit"] = {
        "wall_s_loop": walls["loop"], "wall_s_1_worker": walls["1"], "wall_s_2_workers": walls["2"],
        "speedup_2_vs_1_workers": walls["1"] / walls["2"], "speedup_2_workers_vs_loop": walls["loop"] / walls["2"],
        "overhead_ms_per_task_1_worker_vs_loop": 1e3 * (walls["1"] - walls["loop"]) / len(files),
        "task_s_mean": sum(task_s) / len(task_s), "task_s_max": max(task_s),
        "task_cpu_s_sum": cpu, "cores_obtained": {k: cpu[k] / walls[k] for k in walls},
        "failed": {k: r.n_failed for k, r in results.items()},
        "failures": [f"{r['input']}: {r['error']}" for r in rows if r["status"] == "failed"][:5],
        "identical_bytes_loop_1_2_workers": _same_outputs(tmp / "fit-loop", tmp / "fit-1")
        and _same_outputs(tmp / "fit-loop", tmp / "fit-2"),
        "bytes_to_worker_per_task_mean": sum(len(pickle.dumps((fit_job, *t.args))) for t in
                                             _fit_tasks(files, tmp)) / len(files),
        "bytes_from_worker_per_task_mean": sum((tmp / "fit-loop" / Path(r["output"]).name).stat().st_size
                                               for r in rows if r["status"] == "ok") / len(task_s),
    }

    # 2. the scheduler alone
    from tfs.app.batch.engine import Task

    folder = tmp / "noop"
    folder.mkdir()
    noop = [Task(f"noop {i}", folder / f"n{i}.json", {"i": i}, (i,)) for i in range(args.noop)]
    t_loop, _ = _batch(noop, _noop, SerialRunner(), folder, "noop")
    for t in noop:
        for p in (t.output, t.output.with_name(f".{t.output.name}.stamp")):
            p.unlink()
    cluster, client, _ = _cluster(1)
    try:
        t_dask, _ = _batch(noop, _noop, DaskRunner(client), folder, "noop")
    finally:
        client.close()
        cluster.close()
    out["scheduler"] = {"noop_tasks": args.noop, "ms_per_task_loop": 1e3 * t_loop / args.noop,
                        "ms_per_task_1_worker": 1e3 * t_dask / args.noop,
                        "overhead_ms_per_task": 1e3 * (t_dask - t_loop) / args.noop}

    # 3. the campaign on the default model, 2 workers
    if args.pushes:
        from tfs.app.main import main as tfs_main
        from tfs.datasets import bundled

        model = tmp / "default.json"
        with open(os.devnull, "w") as devnull:
            stdout, sys.stdout = sys.stdout, devnull
            try:
                rc = tfs_main(["fit", str(bundled()), "-o", str(model)])
                t0 = time.perf_counter()
                rc |= tfs_main(["campaign", str(model), "--pushes", str(args.pushes), "--seed", "0", "-o",
                                str(tmp / "campaign"), "--workers", "2"])
                wall = time.perf_counter() - t0
            finally:
                sys.stdout = stdout
        runs = json.loads((tmp / "campaign" / "runs.json").read_text())
        stats = json.loads((tmp / "campaign" / "campaign.json").read_text())["stats"]
        batch = json.loads((tmp / "campaign" / "_batch-campaign.json").read_text())
        task = [r["task_s"] for r in batch if r.get("task_s") is not None]
        cpu = sum(r.get("task_cpu_s", 0.0) for r in batch)
        out["campaign"] = {"pushes": args.pushes, "workers": 2, "exit_status": rc,
                           "wall_s_with_cluster_startup": wall, "runs_per_s": len(runs) / wall,
                           "runs_per_s_per_worker": len(runs) / wall / 2,
                           "task_s_mean": sum(task) / len(task), "task_s_max": max(task),
                           "task_cpu_s_mean": cpu / len(task), "cores_obtained": cpu / wall, "stats": stats,
                           "folder": str(tmp / "campaign")}
    out["load_average_at_end"] = os.getloadavg()
    out["work_folder"] = str(tmp)
    print(json.dumps(out, indent=1 if not args.json else None, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
