"""Figure 6 as in the paper: the push placed mid-movement over a sub-goal switch, both sub-goal policies, and the
recovery as a user sees it (the arm rejoins the unperturbed movement, later by the policy's delay)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["POLICY_HEADERS", "default_push", "policy_rows", "release_jump", "segment_switches_in"]


def default_push(model, robot):
    """The demo's push: the paper's 80 N on the moving arm's hand, over a segment switch of ``model``
    (:func:`robots.experiment.mid_movement_push`).

    Parameters
    ----------
    model : tfs.model.MovementModel
        The movement performed (its timing as performed).
    robot : robots.models.Robot
        The robot (its hand frames, right then left).

    Returns
    -------
    robots.control.Push
        The push.
    """
    from robots.experiment import mid_movement_push

    side = "left" if all(n.startswith("left_") for n in model.joint_names) else "right"
    return mid_movement_push(model, robot.hand_frames[0 if side == "right" else 1])


def segment_switches_in(model, push) -> list[float]:
    """The model's segment switches (whole-movement sub-goals) inside the push window [s].

    Parameters
    ----------
    model : tfs.model.MovementModel
        The movement.
    push : robots.control.Push
        The push.

    Returns
    -------
    list of float
        The switch times inside ``[t_start_s, t_end_s)`` [s].
    """
    return [float(s.t_start_s) for s in model.segments[1:] if push.t_start_s <= s.t_start_s < push.t_end_s]


def release_jump(exp) -> tuple[float, float, float]:
    """What happens at the release, measured: the servo's deflection from the plan just before it, the largest
    change of the plan in one control period, and the largest change of the real arm in one period, around it.

    Parameters
    ----------
    exp : robots.experiment.PushExperiment
        The runs.

    Returns
    -------
    tuple of float
        (max |real - plan| one period before the release, max |plan step|, max |real step| within 0.25 s of the
        release) [rad].
    """
    r = exp.pushed
    k = min(int(round(exp.release_s * r.rate_hz)), r.time_s.size - 1)
    k1 = min(k + int(round(0.25 * r.rate_hz)), r.time_s.size - 1)
    deflection = float(np.max(np.abs(r.q_real[k - 1] - r.q_desired[k - 1])))
    plan_step = float(np.max(np.abs(np.diff(r.q_desired[k - 1:k1 + 1], axis=0))))
    real_step = float(np.max(np.abs(np.diff(r.q_real[k - 1:k1 + 1], axis=0))))
    return deflection, plan_step, real_step


def policy_rows(experiments: dict) -> list[list[str]]:
    """One table row per sub-goal policy (and the time-indexed plan): delay, recovery, sub-goals, final error,
    saturation, peak torque.

    Parameters
    ----------
    experiments : dict of str to robots.experiment.PushExperiment
        Per policy name, its runs.

    Returns
    -------
    list of list of str
        The rows.
    """
    rows = []
    for name, exp in experiments.items():
        runs = [("pushed", f"TFS, {name}")] + ([("indexed", "time-indexed plan")] if exp.indexed is not None else [])
        for run, label in runs:
            rec = exp.recovery(run)
            res = exp.pushed if run == "pushed" else exp.indexed
            ratio = float(np.max(res.saturation.peak_abs_tau_nm / res.saturation.limit_nm))  # every joint
            rows.append([label, f"{rec.delay_s:.2f}",
                         "never" if math.isinf(rec.recovery_s) else f"{rec.recovery_s:.2f}",
                         f"{math.degrees(float(rec.worst_after_window_rad.max())):.2f}",
                         f"{rec.subgoals_passed} / {rec.subgoals_remaining}",
                         f"{math.degrees(float(rec.final_error_rad.max())):.2f}",
                         res.saturation.summary(), f"{ratio:.2f}"])
    return rows


POLICY_HEADERS = ["run", "delay [s]", "back within 1 deg of the delayed unperturbed run after release [s]",
                  "worst deviation from 1.5 s after release [deg]", "sub-goals passed after release",
                  "final posture from the goal [deg]", "saturation", "peak torque / limit"]
"""The headers of :func:`policy_rows`."""
