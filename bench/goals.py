"""Goals in the world: the humanoid reaching around an obstacle, and Cartesian hand targets by IK.

``python bench/goals.py --json [--targets 20] [--seed 0] [--no-robot]``. Prints one JSON object:

- ``obstacle``: the bundled drinking trial (UE-ADL ADL007DR2) on the humanoid at 420 Hz with and without the
  demo's sphere (:data:`robots.obstacle.DEMO_OBSTACLE`): smallest clearance of the hand to the sphere's surface,
  joint limits kept, peak torque / limit, saturation, the deviation from the unobstructed run while the hand is
  away from the obstacle, the final deviation, and the ISS bound of :mod:`proofs.coupling` for the model's pieces
  with the coupling's bound as the input bound;
- ``ik``: the bundled reach (UE-ADL ADL007FR1) re-goaled to ``--targets`` hand targets drawn with
  ``numpy.random.default_rng(seed)``: each a posture uniform within +-0.6 rad of the learned goal per DOF, clipped to
  the URDF limits, put through forward kinematics (so every target is in the workspace). Per target: IK time and
  residual, the plan's hand error at the model's end and 1 s later, and the humanoid's real hand error after
  the movement and 1 s (``--no-robot`` skips the simulations).
Not a test: numbers are measured here, never asserted.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from robots.control import ControlSettings, simulate  # noqa: E402
from robots.experiment import TFSPlanner  # noqa: E402
from robots.ik import canonical_limits, hand_goal_model, hand_position  # noqa: E402
from robots.joint_map import load_joint_map  # noqa: E402
from robots.models import load_robot  # noqa: E402
from robots.obstacle import DEMO_OBSTACLE, demo_obstacle, run_obstacle_experiment  # noqa: E402
from tfs import __version__  # noqa: E402
from tfs.datasets import bundled, load_recording  # noqa: E402
from tfs.model import fit_model  # noqa: E402
from tfs.replay import replay  # noqa: E402


def _stats(a) -> dict:
    a = np.asarray(a, dtype=float)
    return {"median": float(np.median(a)), "max": float(a.max()), "mean": float(a.mean())}


def obstacle_bench(robot, jm_all, control) -> dict:
    """The obstacle figures (module docstring)."""
    from proofs.coupling import model_iss_certificate

    model = fit_model(load_recording(bundled("ADL007DR2angles.csv")))
    kw = demo_obstacle(model, robot, jm_all)
    t0 = time.perf_counter()
    run = run_obstacle_experiment(model, robot, jm_all, kw, control=control)
    wall = time.perf_counter() - t0
    cert = model_iss_certificate(model, run.bound_rad_per_s)
    return {"sphere": {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in kw.items()},
            "settings": DEMO_OBSTACLE,
            "min_clearance_free_m": float(run.clearance_free_m.min()),
            "min_clearance_avoided_m": float(run.clearance_avoided_m.min()),
            "within_joint_limits": run.within_joint_limits, "peak_torque_ratio": run.peak_torque_ratio,
            "saturated": run.avoided.saturation.any_saturated,
            "deviation_away_rad": run.deviation_away_rad, "deviation_away_m": run.deviation_away_m,
            "final_deviation_rad": run.final_deviation_rad,
            "coupling_bound_rad_per_s": run.bound_rad_per_s, "peak_coupling_rad_per_s": run.peak_coupling_rad_per_s,
            "iss_verdict": cert.verdict.value, "iss_largest_plan_bound_rad": cert.evidence["largest_plan_bound_rad"],
            "iss_check_s": cert.wall_time_s, "two_runs_wall_s": wall}


def ik_bench(robot, jm_all, control, n_targets: int, seed: int, with_robot: bool) -> dict:
    """The Cartesian-goal figures (module docstring)."""
    model = fit_model(load_recording(bundled("ADL007FR1angles.csv")))
    jm = jm_all.select(model.joint_names)
    lo, hi = canonical_limits(robot, jm)
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_targets):
        posture = np.clip(model.goal + rng.uniform(-0.6, 0.6, model.n_dofs), lo, hi)
        target = hand_position(robot, jm, posture)
        new, res = hand_goal_model(model, robot, jm, target)
        k_end = int(round(new.duration_s * 100))
        plan = replay(new, rate_hz=100.0, duration_s=new.duration_s + 1.0)
        row = {"target_m": target.tolist(), "ik_ms": 1000 * res.wall_s, "ik_iterations": res.iterations,
               "ik_error_m": res.error_m,
               "plan_end_error_m": float(np.linalg.norm(hand_position(robot, jm, plan.theta[k_end]) - target)),
               "plan_settled_error_m": float(np.linalg.norm(hand_position(robot, jm, plan.theta[-1]) - target))}
        if with_robot:
            q0 = jm.to_q(np.asarray(new.start, dtype=float), robot.neutral())
            sim = simulate(robot, jm, TFSPlanner(new, rate_hz=control.rate_hz), duration_s=new.duration_s + 1.0,
                           control=control, q0=q0)
            row["robot_settled_error_m"] = float(np.linalg.norm(hand_position(robot, jm, sim.q_real[-1]) - target))
            row["robot_peak_torque_ratio"] = float(np.max(sim.saturation.peak_abs_tau_nm / sim.saturation.limit_nm))
        rows.append(row)
        print(f"target {i + 1}/{n_targets}", file=sys.stderr)
    out = {"model": "ADL007FR1angles.csv", "targets": n_targets, "seed": seed,
           "draw": "posture uniform in learned goal +-0.6 rad per DOF, clipped to the URDF limits, then FK",
           "ik_ms": _stats([r["ik_ms"] for r in rows]),
           "ik_error_m": _stats([r["ik_error_m"] for r in rows]),
           "plan_end_error_m": _stats([r["plan_end_error_m"] for r in rows]),
           "plan_settled_error_m": _stats([r["plan_settled_error_m"] for r in rows]), "rows": rows}
    if with_robot:
        out["robot_settled_error_m"] = _stats([r["robot_settled_error_m"] for r in rows])
        out["robot_peak_torque_ratio_max"] = max(r["robot_peak_torque_ratio"] for r in rows)
    return out


def main(argv=None) -> int:
    """Run the benchmark and print its JSON object."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON object (the only output)")
    ap.add_argument("--targets", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-robot", action="store_true", help="IK and plans only, no humanoid runs")
    args = ap.parse_args(argv)
    robot = load_robot("human")
    jm = load_joint_map(robot)
    control = ControlSettings(substeps=8)
    out = {"obstacle": None if args.no_robot else obstacle_bench(robot, jm, control),
           "ik": ik_bench(robot, jm, control, args.targets, args.seed, not args.no_robot),
           "tfs_version": __version__, "python": platform.python_version(), "machine": platform.machine()}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
