"""Benchmark of the humanoid closed loop (``python bench/robot.py --json`` prints one JSON object).

On the bundled drinking model, human.urdf (36 joints simulated), 420 Hz computed torque:
tracking without a push (and which of zero-order hold or plant integration dominates its error), the 80 N wrist
push (plan bend, recovery, torques), and the real-time factor with 4 and with 36 DOFs driven by the TFS;
``whole_body``: the UI-PRMD exercises m01-m10 with every mapped DOF driven (bench/whole_body.py);
``--whole-body-only`` prints that key alone.
``mid_movement_push``: every UE-ADL drinking trial of ``--data`` (right and left arm, the matching hand) pushed
mid-movement (:func:`robots.experiment.mid_movement_push`) under both sub-goal policies, recovery measured
against the unperturbed run delayed by the policy's delay (:mod:`robots.recovery`).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from robots.control import ControlSettings, simulate
from robots.control import PlantDivergedError
from robots.experiment import PAPER_PUSH, TFSPlanner, mid_movement_push, run_model_experiment
from robots.joint_map import identity_joint_map, load_joint_map
from robots.models import load_robot
from tfs import PAPER
from tfs.datasets import bundled, load_recording
from tfs.model import fit_model
from tfs.params import CONTROL_RATE_HZ
from tfs.plan_sample import PlanSample
from tfs.rejoin import DEFAULT_REJOIN_RATE_PER_S
from tfs.stepper import Stepper

try:
    from bench.whole_body import whole_body
except ImportError:  # run as a script without the project root on sys.path: bench/ is sys.path[0]
    from whole_body import whole_body


class _TFSAllJoints:
    """36 DOFs, each a 20-primitive TFS towards a small goal, theta_R fed back: the cost of 36 driven DOFs."""

    def __init__(self, q0, rate_hz: float):
        self.rate_hz = rate_hz
        self.q0 = np.asarray(q0, float)
        self.st = Stepper(self.q0.size, PAPER, rate_hz=rate_hz)
        self.st.configure(G=np.full(self.q0.size, 0.2))

    def reset(self, theta_R0):
        self.st.reset()
        self._thd = self.st.theta_dot.copy()

    def step(self, theta_R):
        self.st.step(theta_R - self.q0)
        thd = self.st.theta_dot.copy()
        thdd = (thd - self._thd) * self.rate_hz
        self._thd = thd
        return PlanSample(theta=self.q0 + self.st.theta, theta_dot=thd, theta_ddot=thdd)


DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

POLICIES = ("timed", "triggered")


def drinking_trials(root: Path) -> list[Path]:
    """Every UE-ADL drinking trial (``ADLnnnD{L,R}k``) under ``root``, trial 1 of every participant and arm first
    (a run cut short has measured every participant)."""
    files = sorted((root / "ue-adl").glob("ADL*/ADL*D[LR][0-9]angles.csv"))
    return sorted(files, key=lambda f: (f.name[-11], f.name[-12], f.name[:6]))


def push_trial(path: Path, robot, joint_map, rejoin=DEFAULT_REJOIN_RATE_PER_S) -> dict:
    """Both policies on one drinking trial pushed mid-movement: one row of ``mid_movement_push.trials``."""
    model = fit_model(load_recording(path))
    side = "left" if all(n.startswith("left_") for n in model.joint_names) else "right"
    push = mid_movement_push(model, robot.hand_frames[0 if side == "right" else 1])
    row = {"file": path.name, "push_s": [round(push.t_start_s, 3), round(push.t_end_s, 3)],
           "switch_s": round(push.t_start_s + (push.t_end_s - push.t_start_s) * 1.6 / 2.5, 3)}
    indexed_peak = None
    for policy in POLICIES:
        try:
            exp = run_model_experiment(model, robot=robot, joint_map=joint_map, pushes=(push,), policy=policy,
                                       control=ControlSettings(substeps=8), with_indexed=indexed_peak is None,
                                       rejoin_rate_per_s=rejoin)
        except PlantDivergedError as exc:
            row[policy] = {"diverged": str(exc)}
            continue
        rec = exp.recovery()
        limits = exp.pushed.saturation.limit_nm[joint_map.select(model.joint_names).index]
        peak = float(np.max(np.abs(exp.pushed.tau).max(axis=0) / limits))  # the driven joints
        if indexed_peak is None:
            indexed_peak = float(np.max(np.abs(exp.indexed.tau).max(axis=0) / limits))
            ri = exp.recovery("indexed")
            row["indexed"] = {"worst_deg": float(np.rad2deg(ri.worst_after_window_rad.max())),
                              "peak_torque_over_limit": indexed_peak,
                              "saturated": exp.indexed.saturation.any_saturated}
        row[policy] = {
            "delay_s": round(rec.delay_s, 3), "recovery_s": rec.recovery_s,
            "worst_deg": float(np.rad2deg(rec.worst_after_window_rad.max())),
            "worst_dof": model.joint_names[int(np.argmax(rec.worst_after_window_rad))],
            "rejoined": rec.rejoined, "subgoals": [rec.subgoals_passed, rec.subgoals_remaining],
            "final_deg": float(np.rad2deg(rec.final_error_rad.max())), "arrived": rec.arrived,
            "free_final_deg": float(np.rad2deg(np.abs(exp.free.q_real[-1] - model.goal).max())),
            "saturated": exp.pushed.saturation.any_saturated, "saturation": exp.pushed.saturation.summary(),
            "peak_torque_over_limit": peak, "peak_torque_over_indexed": peak / max(indexed_peak, 1e-12),
        }
    return row


def mid_movement_summary(rows: list[dict]) -> dict:
    """The figures of ``mid_movement_push`` per policy over the trials."""
    out = {}
    for policy in POLICIES:
        ok = [r[policy] for r in rows if "delay_s" in r.get(policy, {})]
        if not ok:
            out[policy] = {"trials": 0, "diverged": len(rows)}
            continue
        worst = np.array([r["worst_deg"] for r in ok])
        delay = np.array([r["delay_s"] for r in ok])
        out[policy] = {
            "trials": len(ok), "diverged": len(rows) - len(ok),
            "fraction_rejoined_within_1deg_1_5s": float(np.mean([r["rejoined"] for r in ok])),
            "worst_deg_after_1_5s": {"median": float(np.median(worst)), "max": float(worst.max()),
                                     "file": [r["file"] for r in rows if r.get(policy) is ok[int(np.argmax(worst))]][0]},
            "delay_s": {"median": float(np.median(delay)), "max": float(delay.max())},
            "fraction_final_within_0_5deg": float(np.mean([r["final_deg"] <= 0.5 for r in ok])),
            "final_deg_max": float(max(r["final_deg"] for r in ok)),
            "fraction_unperturbed_final_within_0_5deg": float(np.mean([r["free_final_deg"] <= 0.5 for r in ok])),
            "fraction_every_subgoal_passed": float(np.mean([r["subgoals"][0] == r["subgoals"][1] for r in ok])),
            "saturated_trials": int(sum(r["saturated"] for r in ok)),
            "peak_torque_over_limit_max": float(max(r["peak_torque_over_limit"] for r in ok)),
            "indexed_peak_torque_over_limit_max": float(max(r["indexed"]["peak_torque_over_limit"] for r in rows
                                                            if "indexed" in r)),
            "indexed_saturated_trials": int(sum(r["indexed"]["saturated"] for r in rows if "indexed" in r)),
            "peak_torque_over_indexed": {"median": float(np.median([r["peak_torque_over_indexed"] for r in ok])),
                                         "max": float(max(r["peak_torque_over_indexed"] for r in ok))},
        }
    return out


def mid_movement_push_bench(root: Path, every: int = 1, rejoin=DEFAULT_REJOIN_RATE_PER_S) -> dict:
    """``mid_movement_push``: every ``every``-th drinking trial of ``root`` (progress on stderr)."""
    files = drinking_trials(root)[::every]
    if not files:
        raise SystemExit(f"bench/robot.py: error: no UE-ADL drinking trials under {root}/ue-adl; pass --data DIR")
    robot = load_robot("human")
    jm = load_joint_map(robot)
    rows = []
    t0 = time.perf_counter()
    for i, path in enumerate(files):
        rows.append(push_trial(path, robot, jm, rejoin))
        sys.stderr.write(f"[robot] mid-movement push {i + 1}/{len(files)} {path.name} "
                         f"({time.perf_counter() - t0:.0f} s) {json.dumps(rows[-1])}\n")
    return {"files": len(files), **mid_movement_summary(rows), "trials": rows}


def real_time_factors(model, robot, jm, q0) -> dict:
    """``rtf_4dof_tfs`` (the fitted model) and ``rtf_36dof_tfs`` (every joint driven), best of 3 runs of 10 s."""
    def rtf(planner_factory, joint_map, q_init):
        best = 0.0
        for _ in range(3):
            r = simulate(robot, joint_map, planner_factory(), duration_s=10.0, q0=q_init)  # the demo's gains
            best = max(best, r.real_time_factor)
        return best

    qn = robot.neutral()
    return {"rtf_4dof_tfs": rtf(lambda: TFSPlanner(model, rate_hz=CONTROL_RATE_HZ), jm, q0),
            "rtf_36dof_tfs": rtf(lambda: _TFSAllJoints(qn, CONTROL_RATE_HZ), identity_joint_map(robot), qn)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--whole-body-only", action="store_true", help="only the whole_body key (the UI-PRMD exercises)")
    ap.add_argument("--start-at-rest", action="store_true",
                    help="whole_body: start the robot at rest instead of on the plan's start velocity")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the datasets (UE-ADL under DIR/ue-adl)")
    ap.add_argument("--every", type=int, default=1, help="every N-th drinking trial (development subsets)")
    ap.add_argument("--only-mid-movement", action="store_true", help="the mid-movement push figures alone")
    ap.add_argument("--no-rejoin", action="store_true", help="switches from the plan's state (no re-anchoring)")
    ap.add_argument("--speed-only", action="store_true", help="only the real-time factors (rtf_* keys)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.whole_body_only:
        print(json.dumps({"whole_body": whole_body(load_robot("human"), start_at_rest=args.start_at_rest)}))
        return 0
    if args.only_mid_movement:
        rejoin = None if args.no_rejoin else DEFAULT_REJOIN_RATE_PER_S
        print(json.dumps({"mid_movement_push": mid_movement_push_bench(args.data, args.every, rejoin)}))
        return 0
    model = fit_model(load_recording(bundled()))
    robot = load_robot("human")
    jm = load_joint_map(robot).select(model.joint_names)
    q0 = jm.to_q(np.asarray(model.start), robot.neutral())
    out = {}
    if args.speed_only:
        out.update(real_time_factors(model, robot, jm, q0))
        print(json.dumps(out))
        return 0
    # tracking without push: zero-order hold vs plant integration
    track = {}
    for label, kw in {"euler_1_substep": dict(substeps=1), "euler_8_substeps": dict(substeps=8),
                      "rk4_4_substeps": dict(substeps=4, integrator="rk4")}.items():
        r = simulate(robot, jm, TFSPlanner(model, rate_hz=CONTROL_RATE_HZ), duration_s=model.duration_s + 1.0,
                     q0=q0, control=ControlSettings(**kw))
        track[label] = np.rad2deg(np.sqrt(np.mean(r.tracking_error**2, axis=0))).tolist()
    out["tracking_rms_deg"] = dict(zip(model.joint_names, np.array(list(track.values())).T.tolist()))
    out["tracking_rms_deg_columns"] = list(track)
    # the push
    exp = run_model_experiment(model, robot=robot, joint_map=load_joint_map(robot), pushes=(PAPER_PUSH("right_hand"),),
                               control=ControlSettings(substeps=8))
    out["push"] = {
        "plan_bend_deg": float(np.rad2deg(exp.plan_bend_rad)),
        "recovery_s_within_1deg": exp.recovery_time_s(),
        "peak_torque_over_limit": exp.peak_torque_ratio(),
        "max_deviation_deg": np.rad2deg(np.abs(exp.pushed.q_real - exp.free.q_real).max(axis=0)).tolist(),
        "indexed_max_deviation_deg": np.rad2deg(np.abs(exp.indexed.q_real - exp.free.q_real).max(axis=0)).tolist(),
        "saturation": exp.pushed.saturation.summary(),
    }
    out.update(real_time_factors(model, robot, jm, q0))
    out["whole_body"] = whole_body(robot)
    out["mid_movement_push"] = mid_movement_push_bench(args.data, args.every)
    print(json.dumps(out, indent=None if True else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
