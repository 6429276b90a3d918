"""``tfs report [MODEL.json] [--robot ...] [--push ...] -o DIR``: the verification report of a model, or of the
paper's parameters alone when no model is given."""

from __future__ import annotations

from pathlib import Path

from ..checks import parse_pushes
from .demo import check_report_outputs


def register(subparsers) -> None:
    """Add ``tfs report`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("report", help="verification report (HTML + Markdown) for a model or the paper",
                              description=__doc__)
    p.add_argument("model", nargs="?", type=Path, help="movement model (JSON); omit for the paper's parameters")
    p.add_argument("-o", "--output", type=Path, required=True, help="output folder (created if its parent exists)")
    p.add_argument("--robot", default="human", help="robot name or URDF path (default human)")
    p.add_argument("--push", action="append", default=None, metavar="FRAME:NEWTONS:DIRECTION:T0-T1",
                   help="external force (repeatable; default the paper's 80 N down on the wrist, 5.0-7.5 s)")
    p.add_argument("--force", action="store_true", help="overwrite an existing, non-empty output folder")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``tfs report`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from ..report import DemoSettings, run_report

    check_report_outputs(args.output, [("MODEL", args.model), ("--robot", Path(args.robot))])
    pushes = None if args.push is None else parse_pushes(args.push)
    failures = run_report(args.model, args.output, settings=DemoSettings(robot=args.robot, pushes=pushes),
                          force=args.force).failures
    for f in failures:
        print(f"stage {f.stage!r} failed: {f.error}")
    return 1 if failures else 0
