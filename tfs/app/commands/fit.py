"""``tfs fit RECORDING -o MODEL.json``: fit a multi-joint movement model to a recording (:mod:`tfs.model`).

``tfs fit DIR|GLOB|REC... -o MODELS/``: one model per recording, on a Dask cluster (:mod:`tfs.app.batch`).

``tfs fit --online RECORDING [-o MODEL.json]``: the recording replayed through the streaming learner
(:mod:`tfs.online`), its error over time on stdout (:mod:`tfs.app.online_fit`)."""

from __future__ import annotations

import argparse
import sys

from ..batch.cluster import add_cluster_options
from ..batch.inputs import is_batch
from ..checks import UsageError, check_outputs, positive_hz
from ..online_fit import add_online_options, check_online_options


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``tfs fit`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("fit", help="fit a movement model to a recording",
                              description="Segment a recording at its zero-velocity points and fit every segment "
                                          "(paper §2.2, §3.4); write the model as JSON.")
    p.add_argument("recording", nargs="+",
                   help="recording file (our CSV, a UE-ADL .csv or a UI-PRMD .txt[.gz]); several, a folder or a "
                        "glob make a batch")
    p.add_argument("-o", "--output", default=None,
                   help="model file to write (JSON; its folder must exist); for a batch, the models' folder "
                        "(required, except with --online)")
    p.add_argument("--format", default="auto", choices=["auto", "csv", "ue-adl", "ui-prmd"],
                   help="recording format (default: by file name)")
    p.add_argument("--joints", default=None,
                   help="comma-separated joint names to keep (default: the recording's default joints; for UI-PRMD "
                        "the four arm DOFs), or 'all': every recorded joint that a joint map of --robot drives")
    p.add_argument("--robot", default="human",
                   help="with --joints all: the robot whose joint maps choose the joints (default human)")
    p.add_argument("--unit", default=None, choices=["rad", "deg"], help="angle unit of a CSV file (default rad)")
    p.add_argument("--rate", type=positive_hz, default=None, help="sampling rate [Hz] of a CSV without a time column")
    p.add_argument("--force", action="store_true",
                   help="write the model even if it misses its recording by more than the fit check allows")
    p.add_argument("--proved-pieces", action="store_true",
                   help="keep only pieces proved stable at every hold angle, PD-servoed and under computed torque "
                        "(the checks of tfs verify); costs accuracy and fit time")
    add_online_options(p)
    add_cluster_options(p)
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run ``tfs fit`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from tfs.model import parameter_count, save_model

    from ..batch.jobs import fit_recording, fit_settings

    if args.online:
        from ..online_fit import run_online

        return run_online(args)
    check_online_options(args)
    if args.output is None:
        raise UsageError("-o/--output is required (the model file, or the models' folder of a batch), except with "
                         "--online")
    if is_batch(args.recording, args.output):
        from ..batch.commands import batch_fit

        return batch_fit(args)
    args.recording = args.recording[0]
    check_outputs([("-o", args.output)], [("RECORDING", args.recording)])
    model, err = fit_recording(args.recording, fit_settings(args))
    blocked = model.provenance["blocked_robot"]
    save_model(model, args.output)
    pieces = sum(len(dof) for s in model.segments for dof in s.pieces)
    print(f"{args.output}: {len(model.segments)} segments, {pieces} pieces, {model.n_dofs} DOFs, "
          f"{model.duration_s:.2f} s", file=sys.stdout)
    for name, e, n in zip(model.joint_names, err, parameter_count(model)):
        print(f"  {name:28s} replay RMSE / range of motion = " + ("(no motion)" if e != e else f"{100 * e:.3f} %")
              + f", {n} parameters")
    refuted, counts = blocked["refuted"], blocked["counts"]
    print(f"  blocked robot (every hold of each DOF's range): {counts['REFUTED']} of {pieces} pieces REFUTED "
          f"(exact, breaking hold below), {counts['OPEN']} not refuted at the scanned holds "
          "(tfs verify MODEL.json proves or refutes every piece)"
          + ("; all recorded in the model's provenance.blocked_robot" if refuted else ""))
    for r in refuted[:MAX_LISTED]:
        print(f"    REFUTED: segment {r['segment']}, {r['dof']}, piece {r['piece']}, breaking hold {r['hold_rad']:.6g} rad")
    if len(refuted) > MAX_LISTED:
        print(f"    ... and {len(refuted) - MAX_LISTED} more")
    return 0


MAX_LISTED = 10
"""Refuted pieces ``tfs fit`` lists one by one (all are recorded in the model file)."""
