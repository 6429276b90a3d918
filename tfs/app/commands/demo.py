"""``tfs demo [-o DIR] [--quick] [--force]``: the whole job of the paper on the bundled default recording."""

from __future__ import annotations

from pathlib import Path

from ..checks import body_size, check_output_folder, check_outputs


OUTPUT_FILES = ("report.html", "report.md", "model.json")
"""The files a demo or report writes into its folder (figures go to ``figures/``)."""


DEFAULT_OUTPUT = Path("reports/demo")


def check_report_outputs(folder: Path, inputs) -> None:
    """The report folder can be made, and none of the files it gets is an input."""
    check_output_folder("-o", folder)
    if folder.is_dir():
        check_outputs([("-o", folder / name) for name in OUTPUT_FILES], inputs)


def register(subparsers) -> None:
    """Add ``tfs demo`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("demo", help="fit, verify, simulate and report on the bundled recording",
                              description=__doc__)
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="output folder for the report, created if its parent exists (default: reports/demo)")
    p.add_argument("--quick", action="store_true", help="CI variant: skips the time-indexed comparison run")
    p.add_argument("--force", action="store_true", help="overwrite an existing, non-empty output folder")
    p.add_argument("--recording", type=Path, help="another recording instead of the bundled default")
    p.add_argument("--no-3d", action="store_true", help="no animated 3D views in the HTML report (5.6 MB smaller)")
    p.add_argument("--body", type=body_size, metavar="height=METRES,mass=KG",
                   help="perform on the cylinder body scaled to this person (Winter's anthropometry) instead of "
                        "human.urdf, e.g. height=1.75,mass=70")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``tfs demo`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from ..report import DemoSettings, run_demo

    if args.output is None:  # the default folder, with its parent, below the working folder
        args.output = DEFAULT_OUTPUT
        DEFAULT_OUTPUT.parent.mkdir(exist_ok=True)
    check_report_outputs(args.output, [("--recording", args.recording)])
    settings = DemoSettings(quick=args.quick, view3d=not args.no_3d, body=args.body)
    failures = run_demo(args.output, settings=settings, force=args.force,
                        recording_path=args.recording).failures
    for f in failures:
        print(f"stage {f.stage!r} failed: {f.error}")
    return 1 if failures else 0
