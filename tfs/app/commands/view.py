"""``tfs view RUN.csv|MODEL.json [--robot NAME|URDF] [--push ...] [--ghost RUN.csv] [-o FILE.html]``.

Shows the humanoid performing a run in 3D (MeshCat): a RUN.csv of ``tfs simulate`` (its ``NAME.real`` columns, or
``NAME.desired`` with ``--column desired``; a recording in our CSV format works too: its DOF columns; on a URDF
without a shipped joint map the names are its joint names), or a
movement model (its plan, replayed kinematically). ``--push`` draws a push as an arrow while it acts (a RUN.csv
does not record its pushes), ``--ghost`` adds another run as a translucent ghost of the moving limbs. With ``-o``
it writes a self-contained HTML page that plays offline (play/pause, time slider); without, it starts a live
MeshCat viewer on this machine and prints its address (Ctrl-C stops it).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..checks import CommandError, UsageError, check_outputs, parse_pushes, positive_hz


def register(subparsers) -> None:
    """Add ``tfs view`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("view", help="the humanoid performing a run or a model, in 3D (MeshCat)",
                              description=__doc__.splitlines()[0])
    p.add_argument("input", type=Path, help="RUN.csv (from `tfs simulate`, or a recording) or MODEL.json")
    p.add_argument("-o", "--output", type=Path, help="write a self-contained HTML page instead of a live viewer")
    p.add_argument("--robot", default="human", help="robot name (human, cylinder_body, ...) or a URDF path")
    p.add_argument("--root-link", help="for a URDF path: the link fixed to the world")
    p.add_argument("--column", choices=("real", "desired"), default="real",
                   help="which angles of a RUN.csv: the robot's (real, default) or the plan's (desired)")
    p.add_argument("--push", action="append", default=[], metavar="FRAME:NEWTONS:DIRECTION:T0-T1",
                   help="draw a push as an arrow while it acts, e.g. right_hand:80:-y:5.0-7.5 (repeatable)")
    p.add_argument("--ghost", type=Path, help="another RUN.csv drawn as a translucent ghost of the moving limbs")
    p.add_argument("--fps", type=positive_hz, default=None, help="frames per second (default 25)")
    p.add_argument("--open", action="store_true", help="live viewer: open its page in the default browser")
    p.set_defaults(func=run)


def _run_angles(path: Path, column: str, dofs: tuple[str, ...], robot_name: str):
    """(DOF names, angles (K, n) [rad], rate [Hz]) of a run or recording CSV, its DOFs those of the robot's
    joint map; a clear error otherwise."""
    import numpy as np

    from tfs.io_csv import TIME_COLUMNS, read_table

    table = read_table(path)
    header = table.header
    suffix = f".{column}"
    columns = [h for h in header if h.endswith(suffix)] or [h for h in header if h in dofs]
    names = [h.removesuffix(suffix) for h in columns]
    cols = [header.index(h) for h in columns]
    if not names:
        raise CommandError(f"{path}: no NAME{suffix} columns (a run written by tfs simulate) and no joint-angle "
                           f"column robot {robot_name!r} maps (its DOFs: {', '.join(dofs)}); the file has "
                           f"{', '.join(header)}")
    unknown = [h for h, n in zip(columns, names) if n not in dofs]
    if unknown:
        raise CommandError(f"{path}: column(s) {', '.join(unknown)} name DOFs robot {robot_name!r} does not map (it maps {', '.join(dofs)}); name the robot "
                           "the run was made on with --robot")
    time_col = [j for j, h in enumerate(header) if h in TIME_COLUMNS]
    if not time_col:
        raise CommandError(f"{path}: no time column; a run CSV has one (time [s])")
    t = table.values[:, time_col[0]]
    theta = table.values[:, cols]
    if t.size < 2 or not np.all(np.isfinite(theta)) or not np.all(np.diff(t) > 0):
        raise CommandError(f"{path}: needs at least 2 rows, finite angles and increasing times")
    return tuple(names), theta, float(1.0 / np.median(np.diff(t)))


def _configurations(path: Path, args, robot, jm):
    """Robot configurations (K, nq) and their rate [Hz] for ``path`` (a RUN.csv or a MODEL.json)."""
    if path.suffix.lower() == ".json":
        from tfs.model import load_model
        from tfs.replay import replay

        from ..checks import blame

        model = load_model(path)
        missing = [d for d in model.joint_names if d not in jm.dofs]
        if missing:
            raise CommandError(f"MODEL {path}: DOF(s) {', '.join(missing)} are not mapped on robot {robot.name!r} "
                               f"(it maps {', '.join(jm.dofs)}); choose another --robot")
        with blame("MODEL", path):
            plan = replay(model)
        sub = jm.select(model.joint_names)
        return sub.to_q(plan.theta, robot.neutral()), float(model.rate_hz)
    names, theta, rate = _run_angles(path, args.column, jm.dofs, robot.name)
    return jm.select(names).to_q(theta, robot.neutral()), rate


def run(args) -> int:
    """Run ``tfs view`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from robots.joint_map import identity_joint_map, load_joint_map
    from robots.models import RobotError, load_robot
    from robots.scene3d import (FRAME_RATE_HZ, Scene, ViewUnavailableError, actor, frame_indices, push_arrow,
                                robot_visuals)
    from tfs.files import atomic_write

    inputs = [("INPUT", args.input)] + ([("--ghost", args.ghost)] if args.ghost else [])
    if args.output is not None:
        check_outputs([("-o", args.output)], inputs)
    for what, p in inputs:
        if Path(p).suffix.lower() not in (".csv", ".json"):
            raise UsageError(f"{what} {p}: expected a RUN.csv (or a recording .csv) or a MODEL.json")
        if not Path(p).is_file():
            raise UsageError(f"{what} {p}: file not found")
    robot = load_robot(args.robot, root_link=args.root_link)
    pushes = parse_pushes(args.push, robot)
    fps = FRAME_RATE_HZ if args.fps is None else args.fps
    try:
        jm = load_joint_map(robot)
    except RobotError:  # a URDF without a shipped map: the columns name its joints
        jm = identity_joint_map(robot)
    q, rate = _configurations(args.input, args, robot, jm)
    visuals = robot_visuals(robot)
    n_frames = frame_indices(q.shape[0], rate, fps).size
    actors = [actor("run", f"{args.input.name} ({robot.name})", visuals, q, rate_hz=rate, fps=fps,
                    n_frames=n_frames)]
    if args.ghost:
        qg, rate_g = _configurations(args.ghost, args, robot, jm)
        actors.append(actor("ghost", f"ghost: {args.ghost.name}", visuals, qg, rate_hz=rate_g, fps=fps,
                            n_frames=n_frames, color=0x2F6FDF, opacity=0.35, moving_only=True))
    arrows = tuple(push_arrow("run", robot, p, q, rate_hz=rate, n_frames=n_frames, fps=fps) for p in pushes)
    scene = Scene(title=f"{args.input.name} on {robot.name}", fps=fps, n_frames=n_frames, actors=tuple(actors),
                  arrows=arrows)
    try:
        if args.output is not None:
            from robots.scene3d import scene_page

            atomic_write(args.output, scene_page(scene))
            print(f"wrote {args.output}: {n_frames} frames at {fps:g} frames/s ({scene.duration_s:.2f} s), "
                  f"{args.output.stat().st_size / 1e6:.1f} MB; open it in a browser (no network needed)")
            return 0
        from robots.scene3d import show_live

        vis = show_live(scene, open_browser=args.open)
    except ViewUnavailableError as exc:
        raise CommandError(str(exc)) from None
    print(f"live viewer: {vis.url()} (Open Controls > Animations plays it); Ctrl-C stops", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        sys.stderr.write("\n")
    return 0
