"""``tfs rollout MODEL.json -o OUT.csv``: replay a model (optionally with new goals or timing) to a CSV file."""

from __future__ import annotations

import argparse


def _goals(text: str | None) -> dict:
    if not text:
        return {}
    out = {}
    for item in text.split(","):
        if not item.strip():
            continue
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--goal expects NAME=RAD[,NAME=RAD...], got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--goal {name.strip()}: {value!r} is not a number (radians)") from None
    return out


def register(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("rollout", help="replay a movement model to a CSV file",
                              description="Replay a model as a sequence of subgoals (paper §4) and write the plan "
                                          "(time + one column per joint, radians) in our CSV format.")
    p.add_argument("model", help="model file (JSON, from 'tfs fit')")
    p.add_argument("-o", "--output", required=True, help="CSV file to write")
    p.add_argument("--rate", type=float, default=None, help="output rate [Hz] (default: the model's)")
    p.add_argument("--goal", default=None, help="new final goals NAME=RAD,... (absolute radians)")
    p.add_argument("--time-scale", type=float, default=1.0, help="duration factor (2: twice as slow)")
    p.add_argument("--policy", default="timed", choices=["timed", "triggered"],
                   help="switch subgoals at the recorded times or when reached")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from tfs.io_csv import write_csv
    from tfs.model import load_model
    from tfs.replay import replay

    model = load_model(args.model)
    goals = _goals(args.goal)
    if goals:
        model = model.with_goals(goals)
    if args.time_scale != 1.0:
        model = model.with_time_scale(args.time_scale)
    plan = replay(model, rate_hz=args.rate, policy=args.policy)
    cols = {name: plan.theta[:, d] for d, name in enumerate(model.joint_names)}
    write_csv(args.output, cols, time_s=plan.time_s)
    print(f"{args.output}: {plan.time_s.size} samples at {1.0 / (plan.time_s[1] - plan.time_s[0]):.6g} Hz, "
          f"{plan.time_s[-1]:.3f} s, policy {args.policy}")
    return 0
