"""The report's whole-body section: a UI-PRMD exercise performed by the humanoid with every mapped DOF driven.

The bundled Vicon file of m07 (standing shoulder abduction, 117 recorded columns) is fitted to every column a
joint map of the robot drives (as ``tfs fit --joints all``) and performed with each of them driven by its TFS
(:func:`robots.whole_body.perform_whole_body`); the section shows the driven DOFs, tracking, torques against the
URDF limits, key postures beside the recording's, and the traces.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .document import Report, run_stage

__all__ = ["WHOLE_BODY_RECORDING", "plot_whole_body_traces", "stage_whole_body"]

WHOLE_BODY_RECORDING = "m07_s01_e01_angles.txt.gz"
"""The bundled recording the section performs (UI-PRMD Vicon, every joint's Euler angles)."""

_TRACES = 6
"""DOFs drawn in the traces: those with the largest recorded range of motion."""


def plot_whole_body_traces(run, recording, path: str | Path) -> Path:
    """Recorded and real angles of the DOFs that move most, and every DOF's tracking error.

    Parameters
    ----------
    run : robots.whole_body.WholeBodyRun
        The humanoid's run.
    recording : tfs.recording.Recording
        The recording the model was fitted to (its DOFs in the run's order).
    path : str or Path
        The PNG to write.

    Returns
    -------
    Path
        The PNG written.
    """
    from tfs.plotting import pyplot, save_figure

    plt = pyplot()
    res = run.result
    rom = np.ptp(recording.angles_rad, axis=0)
    show = [int(k) for k in np.argsort(rom)[::-1][:_TRACES]]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t_rec = recording.time_s - recording.time_s[0]
    for i, k in enumerate(show):
        color = f"C{i}"
        axes[0].plot(t_rec, np.rad2deg(recording.angles_rad[:, k]), color="k", lw=2.2, alpha=0.25)
        axes[0].plot(res.time_s, np.rad2deg(res.q_real[:, k]), color=color, lw=1.1, label=res.dofs[k])
    axes[0].set_ylabel("angle [deg]")
    axes[0].legend(fontsize=7, ncol=3, loc="best")
    axes[0].set_title(f"{len(res.dofs)} DOFs driven: recorded (grey) and real (colour), the {len(show)} that move "
                      "most", fontsize=9)
    err = np.abs(np.rad2deg(res.tracking_error))
    for k in range(len(res.dofs)):
        axes[1].semilogy(res.time_s, np.maximum(err[:, k], 1e-6), lw=0.7)
    axes[1].axhline(0.1, color="k", ls="--", lw=0.8)
    axes[1].set_ylabel("|plan - real| [deg]\n(every DOF)")
    axes[1].set_xlabel("time [s]")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def stage_whole_body(report: Report, figdir: Path, settings) -> None:
    """Add the whole-body section to ``report`` (module docstring).

    Parameters
    ----------
    report : Report
        The document written to.
    figdir : Path
        Folder of the figure files.
    settings : DemoSettings
        The robot (``settings.robot``: the Vicon columns are mapped on it, not on ``--body``), control rate,
        gains and plant substeps; ``view3d`` for the animated view.
    """
    sec = report.section("The whole body: a UI-PRMD exercise with every mapped DOF driven")

    def work():
        import warnings

        from robots.joint_map import load_joint_map_for, mapped_dofs
        from robots.models import load_robot
        from robots.whole_body import perform_whole_body
        from tfs.datasets import bundled, load_ui_prmd
        from tfs.model import fit_model

        robot = load_robot(settings.robot)
        path = bundled(WHOLE_BODY_RECORDING)
        columns = load_ui_prmd(path, all_columns=True).joint_names
        keep = mapped_dofs(robot, columns)
        if not keep:
            return robot, None, None, None, len(columns)
        rec = load_ui_prmd(path, joints=keep)
        model = fit_model(rec)
        with warnings.catch_warnings():  # a saturation is reported in the section
            warnings.simplefilter("ignore")
            run = perform_whole_body(model, robot, control=settings.control())
        return robot, rec, run, load_joint_map_for(robot, keep), len(columns)

    res, fail = run_stage("whole body", work)
    if fail:
        sec.failure = fail
        return
    robot, rec, run, jm, n_columns = res
    if run is None:
        sec.text(f"No column of {WHOLE_BODY_RECORDING} has a joint map on robot {robot.name!r}: nothing to show.")
        return
    r = run.result
    sat = r.saturation
    sec.text(f"{WHOLE_BODY_RECORDING} (UI-PRMD Vicon, standing shoulder abduction, {n_columns} recorded columns): "
             f"the {len(r.dofs)} columns that a joint map of {robot.name} drives (robots/data/joint_maps/; trunk, "
             "clavicles, shoulders, elbows, hips, knees) fitted as `tfs fit --joints all` does, and performed with "
             f"each driven by its TFS (theta_R fed back), the other {robot.nv - len(r.dofs)} joints held; "
             f"{r.rate_hz:g} Hz, {r.substeps} plant substeps. The robot starts on the plan's start posture and "
             f"velocity (the episode starts mid-movement). Tracking RMS: at most {run.tracking_rms_deg.max():.3f} deg "
             f"({r.dofs[int(np.argmax(run.tracking_rms_deg))]}), median {np.median(run.tracking_rms_deg):.4f} deg; "
             f"non-finite values: {run.non_finite}; peak torque / URDF limit {run.peak_torque_over_limit:.2f} "
             f"({run.peak_torque_joint}); {sat.summary()}; real-time factor {r.real_time_factor:.0f}x.")
    rom = np.rad2deg(np.ptp(rec.angles_rad, axis=0))
    ratio = sat.peak_abs_tau_nm[jm.index] / sat.limit_nm[jm.index]
    sec.table(["DOF (Vicon column)", "URDF joint", "recorded range [deg]", "tracking RMS [deg]",
               "peak torque / limit"],
              [[d, j, f"{a:.1f}", f"{e:.4f}", f"{p:.2f}"]
               for d, j, a, e, p in zip(r.dofs, jm.joints, rom, run.tracking_rms_deg, ratio)])
    from .robot_figures import plot_postures

    n = r.q.shape[0]
    end = min(n - 1, int(round(rec.duration_s * r.rate_hz)))
    ks = [int(round(f * end)) for f in (0.0, 1 / 3, 2 / 3, 1.0)]
    frames = [min(rec.n_samples - 1, int(round(k / r.rate_hz * rec.rate_hz))) for k in ks]
    q_rec = [jm.to_q(rec.angles_rad[f], robot.neutral()) for f in frames]
    post = {"recording (mapped)": [(r.time_s[k], q) for k, q in zip(ks, q_rec)],
            "humanoid": [(r.time_s[k], r.q[k]) for k in ks]}
    pp = plot_postures(robot, post, figdir / "whole_body_postures.png",
                       title=f"{robot.name}: the recording's postures (black) and the humanoid's (red)")
    sec.image(pp, "Whole body: key postures, front and side views, the recorded angles mapped onto the robot "
                  "and the humanoid's run")
    pt = plot_whole_body_traces(run, rec, figdir / "whole_body_traces.png")
    sec.image(pt, "Whole body: recorded and real angles of the DOFs that move most (top); the tracking error of "
                  "every driven DOF against the 0.1 deg line (bottom)")
    if settings.view3d:
        from .scenes3d import add_run_scene

        add_run_scene(sec, robot, r, "tfs3d-scene-whole-body",
                      f"3D: the humanoid performing {WHOLE_BODY_RECORDING} with {len(r.dofs)} DOFs driven")
