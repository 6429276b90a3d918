"""``tfs fit RECORDING -o MODEL.json``: fit a multi-joint movement model to a recording (:mod:`tfs.model`)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from ..checks import CommandError, blame, check_outputs, positive_hz


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``tfs fit`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("fit", help="fit a movement model to a recording",
                              description="Segment a recording at its zero-velocity points and fit every segment "
                                          "(paper §2.2, §3.4); write the model as JSON.")
    p.add_argument("recording", help="recording file (our CSV, a UE-ADL .csv or a UI-PRMD .txt[.gz])")
    p.add_argument("-o", "--output", required=True, help="model file to write (JSON; its folder must exist)")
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
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run ``tfs fit`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from tfs.datasets import load_recording
    from tfs.model import DEFAULT_FIT, fit_model, parameter_count, save_model
    from tfs.replay import relative_rmse, replay

    check_outputs([("-o", args.output)], [("RECORDING", args.recording)])
    if args.joints is not None and args.joints.strip() == "all":
        joints = _all_mapped_joints(args)
    else:
        joints = None if args.joints is None else [j.strip() for j in args.joints.split(",") if j.strip()]
    rec = load_recording(args.recording, format=args.format, rate_hz=args.rate, unit=args.unit, joints=joints)
    with blame("RECORDING", args.recording):
        kw = {"settings": replace(DEFAULT_FIT, proved_pieces=True)} if args.proved_pieces else {}
        model = fit_model(rec, source=str(args.recording), force=args.force, **kw)
        err = relative_rmse(rec.angles_rad, replay(model).theta)
    save_model(model, args.output)
    pieces = sum(len(dof) for s in model.segments for dof in s.pieces)
    print(f"{args.output}: {len(model.segments)} segments, {pieces} pieces, {model.n_dofs} DOFs, "
          f"{model.duration_s:.2f} s", file=sys.stdout)
    for name, e, n in zip(model.joint_names, err, parameter_count(model)):
        print(f"  {name:28s} replay RMSE / range of motion = " + ("(no motion)" if e != e else f"{100 * e:.3f} %")
              + f", {n} parameters")
    return 0


def _all_mapped_joints(args) -> list[str]:
    """``--joints all``: the recorded joints that a shipped joint map of ``--robot`` drives (among every column of
    a UI-PRMD file, the file's joints otherwise); how many are left out is said on stderr."""
    from robots.joint_map import mapped_dofs
    from robots.models import load_robot
    from tfs.datasets import detect_format, load_recording, load_ui_prmd

    robot = load_robot(args.robot)
    fmt = detect_format(str(args.recording)) if args.format == "auto" else args.format
    if fmt == "ui-prmd":  # every column, named <joint>.<axis> (Vicon or Kinect)
        names = list(load_ui_prmd(args.recording, all_columns=True).joint_names)
    else:
        names = list(load_recording(args.recording, format=args.format, rate_hz=args.rate, unit=args.unit).joint_names)
    keep = list(mapped_dofs(robot, names))
    if not keep:
        raise CommandError(f"--joints all: no joint of RECORDING {args.recording} has a map on robot {robot.name!r} "
                           f"(its joints: {', '.join(names[:8])}{', ...' if len(names) > 8 else ''})")
    print(f"--joints all: {len(keep)} of the {len(names)} recorded joints have a map on robot {robot.name!r}; "
          f"not fitted: {len(names) - len(keep)}", file=sys.stderr)
    return keep
