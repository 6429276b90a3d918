"""Monte-Carlo push campaigns on the humanoid (``tfs campaign``), as a batch: one task per run.

Run ``i`` gets the push :func:`robots.campaign.draw_push` draws from seed ``[S, i]``; its result is
``OUT/runs/run-IIIII.json``, written as it arrives with its stamp (:mod:`tfs.app.batch.engine`): an interrupted
campaign resumes, a larger one (more ``--pushes``, same seed) reuses the runs it shares with a smaller one.
Each worker loads the model, the robot and the unperturbed baseline run once (a per-process cache keyed by the
model file's hash and the settings), then simulates only the pushed runs. At the end: ``OUT/runs.csv`` and
``OUT/runs.json`` (one row per run, in run order), ``OUT/campaign.json`` (the settings, the distributions and
summary statistics) and ``OUT/campaign.png`` (histograms, recovery time against push impulse).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from tfs.files import atomic_write

__all__ = ["campaign_job", "write_campaign_report", "campaign_stats"]

_CACHE: dict = {}
"""Per worker process: (model path, model hash, robot, duration) -> (model, robot, joint map, baseline run)."""


def _baseline(model_path: str, model_sha256: str, robot_name: str, duration_s: float):
    """The model, robot, joint map and unperturbed run, built once per process."""
    key = (model_path, model_sha256, robot_name, duration_s)
    if key not in _CACHE:
        from robots.campaign import simulate_run
        from robots.campaign import CAMPAIGN_CONTROL
        from robots.joint_map import load_joint_map
        from robots.models import load_robot
        from tfs.model import load_model

        model = load_model(model_path)
        robot = load_robot(robot_name)
        jm = load_joint_map(robot)
        free = simulate_run(model, robot, jm, duration_s=duration_s, control=CAMPAIGN_CONTROL)
        _CACHE.clear()  # one campaign at a time per worker
        _CACHE[key] = (model, robot, jm, free)
    return _CACHE[key]


def campaign_job(model_path: str, model_sha256: str, robot_name: str, duration_s: float, index: int, seed: int,
                 push: dict):
    """One run of a campaign: the pushed simulation and its metrics, as the run file's text and its row.

    Parameters
    ----------
    model_path : str
        The model file (every worker reads it; its hash keys the per-process cache).
    model_sha256 : str
        Its SHA-256.
    robot_name : str
        The robot.
    duration_s : float
        Simulated time of every run [s].
    index : int
        The run's index.
    seed : int
        The campaign's seed.
    push : dict
        The push (:func:`robots.campaign.push_to_dict`).

    Returns
    -------
    tuple of (str, dict)
        The run as JSON, and its row (index, push, metrics, the time).
    """
    from robots.campaign import CAMPAIGN_CONTROL, push_from_dict, run_push

    t0, c0 = time.perf_counter(), time.process_time()
    model, robot, jm, free = _baseline(model_path, model_sha256, robot_name, duration_s)
    p = push_from_dict(push)
    metrics = run_push(model, robot, jm, free, p, duration_s=duration_s, control=CAMPAIGN_CONTROL)
    record = {"index": index, "seed": seed, "frame": p.frame, "force_x_n": push["force_n"][0],
              "force_y_n": push["force_n"][1], "force_z_n": push["force_n"][2], "t_start_s": p.t_start_s,
              "t_end_s": p.t_end_s, **metrics}
    text = json.dumps(record, indent=1, allow_nan=False) + "\n"
    return text, {**record, "task_s": round(time.perf_counter() - t0, 4),
                  "task_cpu_s": round(time.process_time() - c0, 4)}


def _values(rows, key) -> np.ndarray:
    return np.asarray([r[key] for r in rows if r.get(key) is not None], dtype=float)


def campaign_stats(rows: list) -> dict:
    """Summary statistics of a campaign's runs.

    Parameters
    ----------
    rows : list of dict
        The runs (failed ones carry no metrics).

    Returns
    -------
    dict
        Counts (runs, recovered, saturated, diverged, failed) and median / 95th percentile / max of the recovery
        time, the peak torque ratio and the final error.
    """
    done = [r for r in rows if r.get("status") in ("ok", "skipped")]
    out = {"runs": len(rows), "failed": len(rows) - len(done),
           "recovered": sum(bool(r.get("recovered")) for r in done),
           "saturated": sum(bool(r.get("saturated")) for r in done),
           "diverged": sum(bool(r.get("diverged")) for r in done)}
    for key in ("recovery_s", "peak_torque_ratio", "final_error_deg", "impulse_ns"):
        v = _values(done, key)
        out[key] = ({"median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}
                    if v.size else None)
    return out


def _plot(rows: list, path: Path, title: str) -> Path:
    from tfs.plotting import pyplot, save_figure

    plt = pyplot()
    done = [r for r in rows if r.get("status") in ("ok", "skipped") and not r.get("diverged")]
    fig, ax = plt.subplots(2, 2, figsize=(10, 7))
    rec = [r for r in done if r["recovered"]]
    ax[0, 0].hist(_values(rec, "recovery_s"), bins=20, color="tab:blue")
    ax[0, 0].set(xlabel="recovery time after release [s]", ylabel="runs",
                 title=f"recovered {len(rec)} of {len(done)} (within 1 deg)")
    ax[0, 1].hist(_values(done, "peak_torque_ratio"), bins=20, color="tab:orange")
    ax[0, 1].axvline(1.0, color="k", lw=0.8, ls="--")
    ax[0, 1].set(xlabel="peak |torque| / effort limit", ylabel="runs",
                 title=f"saturated: {sum(bool(r['saturated']) for r in done)} runs")
    ax[1, 0].hist(_values(done, "final_error_deg"), bins=20, color="tab:green")
    ax[1, 0].set(xlabel="final error against the unpushed run [deg]", ylabel="runs")
    imp = _values(rec, "impulse_ns")
    ax[1, 1].scatter(imp, _values(rec, "recovery_s"), s=10, label="recovered")
    late = [r for r in done if not r["recovered"]]
    if late:
        top = max([r["recovery_s"] for r in rec] + [1.0])
        ax[1, 1].scatter(_values(late, "impulse_ns"), np.full(len(late), top * 1.05), marker="^", color="tab:red",
                         s=14, label="not recovered by the end")
    ax[1, 1].set(xlabel="push impulse |F| x duration [N s]", ylabel="recovery time [s]")
    ax[1, 1].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)


def write_campaign_report(rows: list, folder: Path, settings: dict) -> dict:
    """``runs.csv``, ``runs.json``, ``campaign.json`` and ``campaign.png`` in ``folder`` (atomically).

    Parameters
    ----------
    rows : list of dict
        The batch's rows, in run order.
    folder : pathlib.Path
        The campaign's folder.
    settings : dict
        The campaign's settings and distributions (recorded in ``campaign.json``).

    Returns
    -------
    dict
        ``campaign.json``'s content.
    """
    from .engine import csv_text

    keep = [{k: v for k, v in r.items() if k not in ("output", "task_s", "task_cpu_s")} for r in rows]
    atomic_write(folder / "runs.csv", csv_text(keep))
    atomic_write(folder / "runs.json", json.dumps(keep, indent=1, allow_nan=False) + "\n")
    summary = {"settings": settings, "stats": campaign_stats(rows)}
    atomic_write(folder / "campaign.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")
    n = summary["stats"]["runs"]
    _plot(rows, folder / "campaign.png", f"{n} random pushes on {settings['robot']} performing "
                                         f"{Path(settings['model']).name} (seed {settings['seed']})")
    return summary

