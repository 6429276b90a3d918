"""``tfs fit --online RECORDING``: a recording replayed through the streaming learner (:mod:`tfs.online`).

Prints the error over time (one row every ``--every`` seconds of the stream: segments closed, the error while
learning, the closed segments' error), then the final model's error against the recording and against the batch
fit of the same recording, and the cost per sample. ``--csv`` writes the table, ``--plot`` a figure of it, ``-o``
the model.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .checks import UsageError, blame, check_outputs, positive_s

__all__ = ["add_online_options", "check_online_options", "run_online"]

ONLINE_ONLY = ("forgetting", "no_rebase", "realtime", "csv", "plot", "every")


def _forgetting(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (the forgetting factor lambda)") from None
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r}: the forgetting factor lambda must be in (0, 1]")
    return value


def add_online_options(p: argparse.ArgumentParser) -> None:
    """The options of ``tfs fit --online``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        ``tfs fit``'s parser.
    """
    g = p.add_argument_group("streaming learning (--online)")
    g.add_argument("--online", action="store_true",
                   help="replay ONE recording through the streaming learner (RLS while it arrives) and report its "
                        "error over time; -o then optional")
    g.add_argument("--forgetting", type=_forgetting, default=None,
                   help="RLS forgetting factor lambda in (0, 1] (default 1: the batch fit's weights)")
    g.add_argument("--no-rebase", action="store_true",
                   help="keep the weights learned at the provisional goal (one piece per DOF and segment) instead "
                        "of re-basing each segment at its true goal when it closes")
    g.add_argument("--realtime", action="store_true", help="deliver the samples at the recording's rate")
    g.add_argument("--every", type=positive_s, default=None, metavar="S",
                   help="spacing of the table's rows [s] (default 0.5)")
    g.add_argument("--csv", default=None, help="write the error-over-time table as CSV")
    g.add_argument("--plot", default=None, help="write a figure of the error over time (PNG)")


def check_online_options(args) -> None:
    """Refuse the ``--online`` options without ``--online`` (:class:`UsageError`).

    Parameters
    ----------
    args : argparse.Namespace
        ``tfs fit``'s options.
    """
    given = [n for n in ONLINE_ONLY if getattr(args, n) not in (None, False)]
    if given:
        raise UsageError(f"--{given[0].replace('_', '-')} needs --online")


def run_online(args) -> int:
    """``tfs fit --online``; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        ``tfs fit``'s options.

    Returns
    -------
    int
    """
    from tfs.datasets import load_recording
    from tfs.model import fit_model, save_model
    from tfs.online import learn_online
    from tfs.online.replay import TIMELINE_COLUMNS
    from tfs.replay import replay

    if len(args.recording) != 1:
        raise UsageError(f"--online takes one recording, got {len(args.recording)}")
    if args.joints == "all" or args.proved_pieces:
        raise UsageError("--online does not take " + ("--joints all" if args.joints == "all" else "--proved-pieces"))
    path = args.recording[0]
    check_outputs([("-o", args.output), ("--csv", args.csv), ("--plot", args.plot)], [("RECORDING", path)])
    joints = None if args.joints is None else [j.strip() for j in args.joints.split(",") if j.strip()]
    rec = load_recording(path, format=args.format, rate_hz=args.rate, unit=args.unit, joints=joints)
    lam = 1.0 if args.forgetting is None else args.forgetting
    every = 0.5 if args.every is None else args.every
    with blame("RECORDING", path):
        run = learn_online(rec, forgetting=lam, rebase=not args.no_rebase, realtime=args.realtime, every_s=every,
                           force=args.force,
                           progress=lambda k, n: print(f"\r{k}/{n} samples", end="", file=sys.stderr))
        print(file=sys.stderr)
        batch = fit_model(rec, force=True)  # what tfs fit writes
        online_plan, batch_plan = replay(run.model).theta, replay(batch).theta
    print(f"{path}: streamed {rec.angles_rad.shape[0]} samples at {rec.rate_hz:g} Hz, lambda = {lam:g}, "
          f"{'re-based at each true goal' if not args.no_rebase else 'provisional weights kept'}")
    print(f"{'t [s]':>7} {'segments':>8} {'learning RMS [deg]':>19} {'[% ROM]':>8} {'closed RMSE [deg]':>18}")
    for r in run.timeline:
        print(f"{r.t_s:7.2f} {r.segments_closed:8d} {r.learning_rms_deg:19.3f} {r.learning_rel_pct:8.2f} "
              f"{r.closed_rmse_deg:18.4f}")
    rom = np.maximum(np.ptp(rec.angles_rad, axis=0), 1e-12)
    n = min(online_plan.shape[0], rec.angles_rad.shape[0])
    e_rec = np.sqrt(np.mean((online_plan[:n] - rec.angles_rad[:n]) ** 2, axis=0)) / rom
    e_fit = np.sqrt(np.mean((batch_plan[:n] - rec.angles_rad[:n]) ** 2, axis=0)) / rom
    e_batch = np.sqrt(np.mean((online_plan[:n] - batch_plan[:n]) ** 2, axis=0))
    print(f"final model: {len(run.model.segments)} segments (batch fit: {len(batch.segments)}); worst DOF replay "
          f"RMSE / range of motion {100 * e_rec.max():.3f} % (batch fit: {100 * e_fit.max():.3f} %); RMS distance "
          f"from the batch fit's plan {np.rad2deg(e_batch.max()):.3g} deg")
    print(f"cost: {run.cost_per_sample_us:.0f} us per sample on average, the slowest push "
          f"{1e3 * run.push_s.max():.1f} ms (a segment's re-basing)")
    if args.csv:
        from tfs.files import atomic_write

        lines = [",".join(TIMELINE_COLUMNS)] + [",".join(f"{v:.9g}" for v in (r.t_s, r.segments_closed,
                                                r.learning_rms_deg, r.learning_rel_pct, r.closed_rmse_deg))
                                                for r in run.timeline]
        atomic_write(args.csv, "\n".join(lines) + "\n")
        print(f"{args.csv}: the table", file=sys.stderr)
    if args.plot:
        _plot(run, args.plot)
        print(f"{args.plot}: the figure", file=sys.stderr)
    if args.output:
        save_model(run.model, args.output)
        print(f"{args.output}: the online model", file=sys.stderr)
    return 0


def _plot(run, path) -> None:
    """The error over time as a PNG."""
    from tfs.plotting import pyplot, save_figure

    fig, ax = pyplot().subplots(figsize=(7, 3.5))
    t = [r.t_s for r in run.timeline]
    ax.plot(t, [r.learning_rms_deg for r in run.timeline], label="while learning (a-priori RMS, worst DOF)")
    ax.plot(t, [r.closed_rmse_deg for r in run.timeline], label="closed segments (RMSE, worst DOF)")
    ax.set_xlabel("stream time [s]")
    ax.set_ylabel("error [deg]")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    save_figure(fig, path)
