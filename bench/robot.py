"""Benchmark of the humanoid closed loop (``python bench/robot.py --json`` prints one JSON object).

On the bundled drinking model, human.urdf (36 joints simulated), 420 Hz computed torque:
tracking without a push (and which of zero-order hold or plant integration dominates its error), the 80 N wrist
push (plan bend, recovery, torques), and the real-time factor with 4 and with 36 DOFs driven by the TFS;
``whole_body``: the UI-PRMD exercises m01-m10 with every mapped DOF driven (bench/whole_body.py);
``--whole-body-only`` prints that key alone.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import numpy as np

from robots.control import ControlSettings, simulate
from robots.experiment import PAPER_PUSH, TFSPlanner, run_model_experiment
from robots.joint_map import identity_joint_map, load_joint_map
from robots.models import load_robot
from tfs import PAPER
from tfs.datasets import bundled, load_recording
from tfs.model import fit_model
from tfs.params import CONTROL_RATE_HZ
from tfs.plan_sample import PlanSample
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--whole-body-only", action="store_true", help="only the whole_body key (the UI-PRMD exercises)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.whole_body_only:
        print(json.dumps({"whole_body": whole_body(load_robot("human"))}))
        return 0
    model = fit_model(load_recording(bundled()))
    robot = load_robot("human")
    jm = load_joint_map(robot).select(model.joint_names)
    q0 = jm.to_q(np.asarray(model.start), robot.neutral())
    out = {}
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
    # real-time factor, one substep (the default), best of 3
    def rtf(planner_factory, joint_map, q_init):
        best = 0.0
        for _ in range(3):
            r = simulate(robot, joint_map, planner_factory(), duration_s=10.0, q0=q_init)  # the demo's gains
            best = max(best, r.real_time_factor)
        return best

    out["rtf_4dof_tfs"] = rtf(lambda: TFSPlanner(model, rate_hz=CONTROL_RATE_HZ), jm, q0)
    all_jm = identity_joint_map(robot)
    qn = robot.neutral()
    out["rtf_36dof_tfs"] = rtf(lambda: _TFSAllJoints(qn, CONTROL_RATE_HZ), all_jm, qn)
    out["whole_body"] = whole_body(robot)
    print(json.dumps(out, indent=None if True else 2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
