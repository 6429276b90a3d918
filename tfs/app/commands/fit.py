"""``tfs fit RECORDING -o MODEL.json``: fit a multi-joint movement model to a recording (:mod:`tfs.model`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from ..checks import blame, check_outputs, positive_hz


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``tfs fit`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("fit", help="fit a movement model to a recording",
                              description="Segment a recording at its zero-velocity points and fit every segment "
                                          "(paper §2.2, §3.4); write the model as JSON.")
    p.add_argument("recording", help="recording file (our CSV, a UE-ADL .csv or a UI-PRMD .txt[.gz])")
    p.add_argument("-o", "--output", required=True, help="model file to write (JSON; its folder must exist)")
    p.add_argument("--format", default="auto", choices=["auto", "csv", "ue-adl", "ui-prmd"],
                   help="recording format (default: by file name)")
    p.add_argument("--joints", default=None, help="comma-separated joint names to keep (default: all)")
    p.add_argument("--unit", default=None, choices=["rad", "deg"], help="angle unit of a CSV file (default rad)")
    p.add_argument("--rate", type=positive_hz, default=None, help="sampling rate [Hz] of a CSV without a time column")
    p.add_argument("--force", action="store_true",
                   help="write the model even if it misses its recording by more than the fit check allows")
    p.add_argument("--proved-pieces", action="store_true",
                   help="keep only pieces proved stable at every hold angle, PD-servoed and under computed torque "
                        "(the checks of tfs verify); costs accuracy and fit time")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run ``tfs fit`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from tfs.datasets import load_recording
    from tfs.model import DEFAULT_FIT, fit_model, parameter_count, save_model
    from tfs.replay import relative_rmse, replay

    check_outputs([("-o", args.output)], [("RECORDING", args.recording)])
    joints = None if args.joints is None else [j.strip() for j in args.joints.split(",") if j.strip()]
    rec = load_recording(args.recording, format=args.format, rate_hz=args.rate, unit=args.unit, joints=joints)
    with blame("RECORDING", args.recording):
        kw = {"settings": replace(DEFAULT_FIT, proved_pieces=True)} if args.proved_pieces else {}
        model = fit_model(rec, source=str(args.recording), force=args.force, **kw)
        err = relative_rmse(rec.angles_rad, replay(model).theta)
    blocked = _blocked_report(model)
    model = replace(model, provenance={**model.provenance, "blocked_robot": blocked})
    save_model(model, args.output)
    pieces = sum(len(dof) for s in model.segments for dof in s.pieces)
    print(f"{args.output}: {len(model.segments)} segments, {pieces} pieces, {model.n_dofs} DOFs, "
          f"{model.duration_s:.2f} s", file=sys.stdout)
    for name, e, n in zip(model.joint_names, err, parameter_count(model)):
        print(f"  {name:28s} replay RMSE / range of motion = " + ("(no motion)" if e != e else f"{100 * e:.3f} %")
              + f", {n} parameters")
    bad = blocked["refuted"] + blocked["open"]
    print(f"  blocked robot (every hold of each DOF's range, exact): {blocked['counts']['PROVED']} PROVED, "
          f"{blocked['counts']['REFUTED']} REFUTED, {blocked['counts']['OPEN']} OPEN of {pieces} pieces"
          + (" (recorded in the model's provenance.blocked_robot; tfs verify MODEL.json has the details)" if bad
             else ""))
    for r in bad[:MAX_LISTED]:
        print(f"    {r['verdict']}: segment {r['segment']}, {r['dof']}, piece {r['piece']}"
              + (f", breaking hold {r['hold_rad']:.6g} rad" if r.get("hold_rad") is not None else ""))
    if len(bad) > MAX_LISTED:
        print(f"    ... and {len(bad) - MAX_LISTED} more")
    return 0


MAX_LISTED = 10
"""Refuted or open pieces ``tfs fit`` lists one by one (all are recorded in the model file)."""


def _blocked_report(model) -> dict:
    """The blocked-robot verdict of every piece (:func:`proofs.pieces.decide_blocked`, the decision
    ``tfs verify`` makes): counts, and each REFUTED piece with its breaking hold, each OPEN one."""
    from proofs.pieces import decide_blocked, model_piece_systems

    counts = {"PROVED": 0, "REFUTED": 0, "OPEN": 0}
    refuted, undecided = [], []
    for k, name, j, sys_ in model_piece_systems(model):
        try:
            verdict, _, witness = decide_blocked(sys_)
            verdict = verdict.value
        except Exception:  # noqa: BLE001 - a tool failure is OPEN
            verdict, witness = "OPEN", None
        counts[verdict] = counts.get(verdict, 0) + 1
        row = {"verdict": verdict, "segment": k, "dof": name, "piece": j}
        if verdict == "REFUTED":
            refuted.append({**row, "hold_rad": float(witness["hold_rad"])})
        elif verdict == "OPEN":
            undecided.append(row)
    return {"counts": counts, "refuted": refuted, "open": undecided}
