"""The report's section on coupling terms: the humanoid reaches around a sphere near its hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .document import Report, run_stage

__all__ = ["stage_obstacle"]


def stage_obstacle(report: Report, figdir: Path, model, settings) -> None:
    """Add the obstacle section: the model on the humanoid with and without the demo's sphere
    (:data:`robots.obstacle.DEMO_OBSTACLE`), the clearance, the limits, the deviation, and the ISS bound.

    Parameters
    ----------
    report : Report
        The document written to.
    figdir : Path
        Folder of the figure files.
    model : MovementModel
        The movement performed.
    settings : DemoSettings
        The robot and the controller.
    """
    sec = report.section("Coupling terms: reaching around an obstacle")

    def work():
        from robots.joint_map import load_joint_map_for
        from robots.obstacle import demo_obstacle, run_obstacle_experiment
        from tfs.plotting import pyplot, save_figure

        robot = settings.load_robot()
        jm = load_joint_map_for(robot, model.joint_names)
        kw = demo_obstacle(model, robot, jm)
        run = run_obstacle_experiment(model, robot, jm, kw, control=settings.control())
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(7, 3))
        t = run.free.time_s
        ax.plot(t, 100 * run.clearance_free_m, "k--", label="without the coupling term")
        ax.plot(t, 100 * run.clearance_avoided_m, "r", label="with it")
        ax.axhline(0, color="grey", lw=0.8)
        ax.axhline(100 * kw["influence_m"], color="grey", lw=0.8, ls=":")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("hand to sphere surface [cm]")
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
        path = save_figure(fig, figdir / "obstacle.png")
        return kw, run, path

    res, fail = run_stage("obstacle", work)
    if fail:
        sec.failure = fail
        return
    kw, run, path = res
    c = np.asarray(kw["centre_m"])
    sec.text(f"A sphere of radius {100 * kw['radius_m']:.0f} cm at ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) m, beside "
             "the hand's unobstructed path, repels the hand within "
             f"{100 * kw['influence_m']:.0f} cm of its surface through a bounded coupling term of eq. 1 "
             f"(|C| <= {run.bound_rad_per_s:g} rad/s; robots/obstacle.py). Smallest clearance "
             f"{1000 * run.clearance_avoided_m.min():.1f} mm with it, {1000 * run.clearance_free_m.min():.1f} mm "
             f"without; joint limits {'kept' if run.within_joint_limits else 'NOT kept'}; peak torque "
             f"{run.peak_torque_ratio:.2f} of the limit; away from the obstacle the movement differs from the "
             f"unobstructed one by at most {np.rad2deg(run.deviation_away_rad):.1f} deg "
             f"({1000 * run.deviation_away_m:.0f} mm at the hand) and ends "
             f"{np.rad2deg(run.final_deviation_rad):.4f} deg from it. With a bounded input the proofs keep an "
             "input-to-state bound of every primitive (proofs/coupling.py); it is conservative.")
    sec.image(path, "The hand's distance to the sphere's surface (0: touching; dotted: the edge of the shell where "
                    "the repulsion acts)")
