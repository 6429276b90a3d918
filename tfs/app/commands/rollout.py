"""``tfs rollout MODEL.json -o OUT.csv``: replay a model (optionally with new goals, a hand target or new timing) to a CSV file."""

from __future__ import annotations

import argparse

from ..checks import UsageError, blame, check_outputs, check_plan, check_samples, positive, positive_hz


def parse_goals(text: str | None) -> dict[str, float]:
    """``NAME=RAD[,NAME=RAD...]`` as ``{name: goal [rad]}``; each goal follows the plausible-angle rule
    (:func:`tfs.recording.implausible_angle`), a DOF named twice is refused."""
    from tfs.recording import implausible_angle

    if not text:
        return {}
    out: dict[str, float] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--goal expects NAME=RAD[,NAME=RAD...], got {item!r}")
        try:
            goal = float(value)
        except ValueError:
            raise UsageError(f"--goal {name}: {value.strip()!r} is not a number (radians)") from None
        problem = implausible_angle(goal)
        if problem:
            raise UsageError(f"--goal {name}={value.strip()}: the goal {problem}; --goal takes radians")
        if name in out:
            raise UsageError(f"--goal names {name} twice ({out[name]:g} and {goal:g}); give each DOF once")
        out[name] = goal
    return out


def parse_point(text: str | None, option: str = "--hand-goal"):
    """``X,Y,Z`` [m] as three finite floats (None when not given)."""
    import math

    if text is None:
        return None
    parts = [t.strip() for t in text.split(",")]
    try:
        xyz = [float(t) for t in parts]
    except ValueError:
        xyz = []
    if len(xyz) != 3 or not all(math.isfinite(v) for v in xyz):
        raise UsageError(f"{option} expects X,Y,Z in metres (the robot's world frame), got {text!r}")
    return xyz


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``tfs rollout`` to the sub-command set (the protocol: :mod:`tfs.app.commands`)."""
    p = subparsers.add_parser("rollout", help="replay a movement model to a CSV file",
                              description="Replay a model as a sequence of subgoals (paper §4) and write the plan "
                                          "(time + one column per joint, radians) in our CSV format.")
    p.add_argument("model", help="model file (JSON, from 'tfs fit')")
    p.add_argument("-o", "--output", required=True, help="CSV file to write (its folder must exist)")
    p.add_argument("--rate", type=positive_hz, default=None, help="output rate [Hz] (default: the model's)")
    p.add_argument("--goal", default=None, help="new final goals NAME=RAD,... (absolute radians)")
    p.add_argument("--hand-goal", default=None, metavar="X,Y,Z",
                   help="move the final posture so that the hand is at this point of the robot's world [m] "
                        "(inverse kinematics with joint limits, robots/ik.py)")
    p.add_argument("--robot", default="human", help="the robot of --hand-goal (name or URDF path)")
    p.add_argument("--time-scale", type=positive, default=1.0, help="duration factor (2: twice as slow)")
    p.add_argument("--policy", default="timed", choices=["timed", "triggered"],
                   help="switch subgoals at the recorded times or when reached")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Run ``tfs rollout`` with its parsed options; returns the exit status (:mod:`tfs.app.commands`)."""
    from tfs.io_csv import write_csv
    from tfs.model import load_model
    from tfs.replay import replay

    check_outputs([("-o", args.output)], [("MODEL", args.model)])
    goals = parse_goals(args.goal)
    hand_goal = parse_point(args.hand_goal)
    model = load_model(args.model)
    rate = model.rate_hz if args.rate is None else args.rate
    duration = args.time_scale * model.duration_s
    longest = 3.0 * duration + 1.0 if args.policy == "triggered" else duration  # as tfs.replay.replay runs it
    scaled = f" with --time-scale {args.time_scale:g}" if args.time_scale != 1.0 else ""
    check_samples(duration, rate, longest_s=longest, what=f"MODEL {args.model}{scaled}",
                  options="--rate or --time-scale")
    unknown = [name for name in goals if name not in model.joint_names]
    if unknown:
        raise UsageError(f"--goal {unknown[0]}: MODEL {args.model} has no such DOF; it has "
                         f"{', '.join(model.joint_names)}")
    if hand_goal is not None:
        model = _hand_goal(model, args, hand_goal, set(goals))
    with blame("MODEL", args.model):
        if goals:
            model = model.with_goals(goals)
        if args.time_scale != 1.0:
            model = model.with_time_scale(args.time_scale)
        plan = replay(model, rate_hz=args.rate, policy=args.policy)
    check_plan(plan.theta, model, f"MODEL {args.model}")
    cols = {name: plan.theta[:, d] for d, name in enumerate(model.joint_names)}
    write_csv(args.output, cols, time_s=plan.time_s)
    print(f"{args.output}: {plan.time_s.size} samples at {rate:.6g} Hz, {plan.time_s[-1]:.3f} s, policy {args.policy}")
    return 0


def _hand_goal(model, args, target, given):
    """The model re-goaled so that its final posture puts the hand at ``target`` [m]; prints the IK's result."""
    from robots.ik import UnreachableTargetError, hand_goal_model
    from robots.joint_map import load_joint_map_for
    from robots.models import RobotError, load_robot

    from ..checks import CommandError

    try:
        robot = load_robot(args.robot)
        jm = load_joint_map_for(robot, [d for d in model.joint_names if d.startswith(("right_", "left_"))])
    except RobotError as exc:
        raise UsageError(f"--robot {args.robot}: {exc}") from None
    both = sorted(given & set(jm.dofs))
    if both:
        raise UsageError(f"--goal {both[0]} and --hand-goal both set that DOF's final goal; give one of them")
    try:
        new, res = hand_goal_model(model, robot, jm, target)
    except UnreachableTargetError as exc:
        raise CommandError(f"--hand-goal: {exc}") from None
    except RobotError as exc:
        raise CommandError(f"--hand-goal with MODEL {args.model}: {exc}") from None
    print(f"--hand-goal: IK reached ({', '.join(f'{v:.3f}' for v in res.position_m)}) m within "
          f"{1000 * res.error_m:.3f} mm in {res.iterations} iterations ({1000 * res.wall_s:.1f} ms); final goals "
          + ", ".join(f"{d}={v:.4f}" for d, v in zip(jm.dofs, res.theta)) + " rad")
    return new
