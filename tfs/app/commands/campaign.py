"""``tfs campaign MODEL.json --pushes N [--seed S] [-o DIR]``: random pushes on the humanoid, and what they did.

Run ``i`` pushes the humanoid performing the model once, with a push drawn from seed ``[S, i]``
(:mod:`robots.campaign`: magnitude uniform 20-120 N, direction uniform on the sphere, onset uniform over the
movement, duration uniform 0.1-2.5 s, the frame uniformly the hand, the forearm or the upper arm of the driven
side). The runs go to a Dask cluster (:mod:`tfs.app.batch`), each written to ``DIR/runs/`` as it completes; at the
end ``DIR/runs.csv`` / ``.json``, ``DIR/campaign.json`` and ``DIR/campaign.png``. A re-run skips the runs done.
"""

from __future__ import annotations

from pathlib import Path

from ..checks import UsageError, blame, count, nonnegative_s


def register(subparsers) -> None:
    """Add ``tfs campaign`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    from ..batch.cluster import add_cluster_options

    p = subparsers.add_parser("campaign", help="Monte-Carlo push campaign on the humanoid (runs on Dask)",
                              description=__doc__.splitlines()[0])
    p.add_argument("model", type=Path, help="movement model (JSON, from `tfs fit`)")
    p.add_argument("--pushes", type=count, required=True, help="number of pushed runs")
    p.add_argument("--seed", type=int, default=0, help="the campaign's seed (>= 0, default 0)")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="campaign folder, created if its parent exists (default: MODEL's name + '-campaign')")
    p.add_argument("--robot", default="human", help="robot name (default human)")
    p.add_argument("--settle", type=nonnegative_s, default=1.5,
                   help="seconds simulated after the latest possible release (default 1.5)")
    add_cluster_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``tfs campaign`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from robots.campaign import (CAMPAIGN_CONTROL, DEFAULT_DISTRIBUTION, campaign_duration_s, draw_push,
                                 push_to_dict)
    from robots.joint_map import load_joint_map
    from robots.models import load_robot
    from tfs.files import ensure_folder
    from tfs.model import load_model
    from tfs.params import PAPER

    from ..batch.campaign import campaign_job, write_campaign_report
    from ..batch.cluster import StepperPlugin
    from ..batch.commands import execute
    from ..batch.engine import Task, file_sha256, fingerprint
    from ..checks import check_output_folder

    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    model = load_model(args.model)
    robot = load_robot(args.robot)
    with blame("MODEL", args.model):
        load_joint_map(robot).select(model.joint_names)  # every DOF of the model has a joint on the robot
    folder = args.output if args.output is not None else args.model.with_name(args.model.stem + "-campaign")
    check_output_folder("-o", folder)
    side = "left" if all(n.startswith("left_") for n in model.joint_names) else "right"
    frames = {f.name for f in robot.model.frames}
    missing = [f"{side}_{s}" for s in DEFAULT_DISTRIBUTION.frames if f"{side}_{s}" not in frames]
    if missing:
        raise UsageError(f"--robot {args.robot}: has no frame {', '.join(missing)} to push")
    duration = campaign_duration_s(model.duration_s, args.settle)
    runs = ensure_folder(ensure_folder(folder) / "runs")
    sha = file_sha256(args.model)
    settings = {"model": str(args.model), "model_sha256": sha, "robot": args.robot, "seed": args.seed,
                "settle_s": args.settle, "duration_s": duration, "plant_substeps": CAMPAIGN_CONTROL.substeps,
                "distribution": DEFAULT_DISTRIBUTION.to_dict()}
    tasks = []
    for i in range(args.pushes):
        push = push_to_dict(draw_push(args.seed, i, side=side, movement_s=model.duration_s))
        fp = fingerprint(sha, {**{k: v for k, v in settings.items() if k != "model"}, "index": i})
        tasks.append(Task(f"run {i}", runs / f"run-{i:05d}.json", fp,
                          (str(args.model), sha, args.robot, duration, i, args.seed, push)))
    result = execute("campaign", tasks, campaign_job, folder, args,
                     plugin=StepperPlugin((PAPER.n_primitives,), robots=True))
    summary = write_campaign_report(result.rows, folder, {**settings, "pushes": args.pushes})
    s = summary["stats"]
    print(f"wrote {folder}/campaign.png, runs.csv, campaign.json: {s['recovered']} of {s['runs']} runs recovered "
          f"within 1 deg, {s['saturated']} saturated, {s['diverged']} diverged, {s['failed']} failed")
    return 1 if s["failed"] else 0
