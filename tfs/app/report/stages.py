"""The stages of the demo and the report: each adds one section (or its failure) to the report.

A stage runs its work through :func:`~tfs.app.report.document.run_stage`, so a failed stage is shown in the report
(which stage, and why) while the other stages still run.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tfs.params import TFSParams

from .document import Report, run_stage

if TYPE_CHECKING:
    from .demo import DemoSettings

__all__ = ["stage_figure2", "stage_model", "stage_paper_figures", "stage_proofs", "stage_robot"]

def stage_paper_figures(report: Report, figdir: Path, params: TFSParams) -> None:
    """Add the section with the paper's Figures 1 and 3 (one primitive, unperturbed and perturbed) to ``report``.

    Parameters
    ----------
    report : Report
        The document written to.
    figdir : Path
        Folder of the figure files.
    params : TFSParams
        The TFS parameters plotted.
    """
    from tfs.figures import figure1_data, figure3_data, plot_figure1, plot_figure3

    sec = report.section("Figures 1 and 3: the primitives, and a perturbed plan")

    def work():
        f1 = figure1_data(params)
        f3 = figure3_data(params)
        return f1, f3, plot_figure1(f1, figdir / "figure1.png"), plot_figure3(f3, figdir / "figure3.png")

    res, fail = run_stage("figures 1, 3", work)
    if fail:
        sec.failure = fail
        return
    f1, f3, p1, p3 = res
    peaks = f1.peak_time_s
    sec.text(f"Figure 1: the {params.n_primitives} primitives driven to G = 1 from rest. Velocity peaks from "
             f"{peaks[-1]:.2f} s (tau = {params.tau[-1]:g} 1/s) to {peaks[0]:.2f} s (tau = {params.tau[0]:g} 1/s); "
             f"overshoot at most {max(0.0, float(f1.x.max() - 1)):.1e}.")
    sec.image(p1, "Figure 1: primitive positions x_i and bell-shaped velocities v_i for G = 1")
    dev = np.abs(f3.perturbed.theta[:, 0] - f3.unperturbed.theta[:, 0])
    sec.text(f"Figure 3: theta_R forced to {f3.theta_R_forced_rad:g} rad from {f3.window_s[0]:g} to "
             f"{f3.window_s[1]:g} s. Largest deviation from the unperturbed plan {dev.max():.3f} rad; final "
             f"|theta - G| = {abs(f3.perturbed.theta[-1, 0] - f3.goal_rad):.1e} rad.")
    sec.image(p3, "Figure 3: the plan slows while the robot is held, then returns to the unperturbed trajectory")


def stage_figure2(report: Report, figdir: Path, params: TFSParams) -> None:
    """Add the section with Figure 2 (a fitted elbow reach of the bundled recording) to ``report``.

    Parameters
    ----------
    report : Report
        The document written to.
    figdir : Path
        Folder of the figure files.
    params : TFSParams
        The TFS parameters of the fit.
    """
    from tfs.datasets import bundled, load_recording
    from tfs.figures import figure2_data, plot_figure2

    sec = report.section("Figure 2: fit of a real elbow reach")

    def work():
        rec = load_recording(bundled("ADL007FR1angles.csv"))
        elbow = rec.angles_rad[:, rec.joint_names.index("right_elbow_flexion")]
        f2 = figure2_data(elbow, rate_hz=rec.rate_hz, params=params, label="right elbow, UE-ADL ADL007 reach forward")
        return f2, plot_figure2(f2, figdir / "figure2.png")

    res, fail = run_stage("figure 2", work)
    if fail:
        sec.failure = fail
        return
    f2, p2 = res
    sec.text(f"One segment, {params.n_primitives} primitives, constrained least squares on velocity. Position RMSE "
             f"{100 * f2.relative_rmse:.2f} % of the elbow's range of motion "
             f"({np.rad2deg(np.ptp(f2.theta_recorded)):.1f} deg).")
    sec.image(p2, "Figure 2: recorded (black) and fitted (red) elbow angle and velocity")


def stage_proofs(report: Report, params: TFSParams, model=None) -> list:
    """Add the stability section (paper-level claims, and every piece of ``model`` when given) to ``report``.

    Parameters
    ----------
    report : Report
        The document written to.
    params : TFSParams
        The parameters of the paper-level claims.
    model : Model, optional
        A fitted model whose pieces are verified as they run.

    Returns
    -------
    list of Certificate
        Every certificate shown (empty when the stage failed).
    """
    sec = report.section("Stability claims (proofs/)")

    def work():
        import proofs

        certs = proofs.verify(params, include_tier1=True)
        if model is not None:
            from proofs.tier2 import verify_model

            certs += verify_model(model)
        return certs

    certs, fail = run_stage("verify", work)
    if fail:
        sec.failure = fail
        return []
    rows = []
    for c in certs:
        d = c.to_dict()
        rows.append([d.get("obligation_id"), d.get("verdict"), d.get("expected") or "", d.get("method"),
                     "; ".join(d.get("assumptions") or []) if isinstance(d.get("assumptions"), (list, tuple))
                     else d.get("assumptions", ""), f"{d.get('wall_time_s', 0):.3f}", "yes" if c.ok else "NO"])
    n_ok = sum(c.ok for c in certs)
    sec.text(f"{n_ok} of {len(certs)} obligations got their expected verdict. PROVED means exact symbolic or "
             "rational arithmetic on the CasADi graphs the code runs; REFUTED comes with a witness.")
    sec.table(["id", "verdict", "expected", "method", "assumptions", "time [s]", "ok"], rows)
    return certs


def stage_model(report: Report, figdir: Path, rec, params: TFSParams, *, out_dir: Path, model=None):
    """Fit the multi-joint model (unless given), save it, replay it, tabulate the fit error per segment and DOF,
    Figure 5."""
    from tfs.model import fit_model, save_model
    from tfs.replay import replay

    sec = report.section("The movement model (segments, sub-goals, fit error)")
    given = model

    def work():
        m = fit_model(rec, params=params) if given is None else given
        save_model(m, out_dir / "model.json")
        return m, replay(m)  # at the model's rate, as Figure 5

    res, fail = run_stage("fit model" if given is None else "replay model", work)
    if fail:
        sec.failure = fail
        return None
    model, plan = res
    n_pieces = sum(len(dof) for seg in model.segments for dof in seg.pieces)
    t_rec = rec.time_s - rec.time_s[0]
    T = min(plan.theta.shape[0], rec.n_samples)
    err = plan.theta[:T] - rec.angles_rad[:T]
    rom = np.ptp(rec.angles_rad, axis=0)
    sec.text(f"{len(model.segments)} segments cut at zero-velocity points of the whole movement, {n_pieces} "
             f"per-DOF pieces (sub-goals), {params.n_primitives} primitives each. Replayed with the original timing "
             f"at {model.rate_hz:g} Hz (the recording's rate; the same replay as Figure 5: the converged solution of "
             "the model's ODE, which every rate reproduces, the robot's 420 Hz included) and compared with the "
             "recording sample by sample; RMSE relative to each DOF's range of motion in the recording. Model file: "
             "model.json.")
    rows = []
    for k, seg in enumerate(model.segments):
        m = (t_rec[:T] >= seg.t_start_s - 1e-9) & (t_rec[:T] <= seg.t_end_s + 1e-9)
        for d, name in enumerate(model.joint_names):
            rmse = float(np.sqrt(np.mean(err[m, d] ** 2)))
            rows.append([k, f"{seg.t_start_s:.2f}-{seg.t_end_s:.2f}", name, len(seg.pieces[d]),
                         f"{np.rad2deg(seg.goal[d]):.1f}", f"{np.rad2deg(rmse):.3f}",
                         f"{100 * rmse / rom[d]:.3f}" if rom[d] > 0 else "-"])
    total = np.sqrt(np.mean(err**2, axis=0))
    for d, name in enumerate(model.joint_names):
        rows.append(["all", f"0-{model.duration_s:.2f}", name, "", f"{np.rad2deg(model.goal[d]):.1f}",
                     f"{np.rad2deg(total[d]):.3f}", f"{100 * total[d] / rom[d]:.3f}" if rom[d] > 0 else "-"])
    sec.table(["segment", "time [s]", "DOF", "pieces", "subgoal [deg]", "RMSE [deg]", "RMSE / ROM [%]"], rows)
    fig, fail5 = run_stage("figure 5", lambda: _figure5(model, rec, figdir / "figure5.png"))
    if fail5:
        sec.failure = fail5
    else:
        sec.image(fig, "Figure 5: recorded (black) and replayed model (red) of the four arm DOFs, segment "
                       "boundaries drawn")
    return model


def _figure5(model, rec, path: Path) -> Path:
    from .model_figures import figure5

    return figure5(path, recording=rec, model=model).path


def stage_robot(report: Report, figdir: Path, model, settings: DemoSettings) -> None:
    """The humanoid performs the model without and with the push (Figure 6, torques, key postures)."""
    from robots.experiment import run_model_experiment
    from robots.joint_map import load_joint_map
    from tfs.rejoin import DEFAULT_REJOIN_RATE_PER_S
    from .figure6 import POLICY_HEADERS, default_push, policy_rows, release_jump, segment_switches_in
    from .robot_figures import plot_figure6, plot_postures, plot_torques

    sec = report.section("The humanoid: computed-torque control at 420 Hz, and the push (Figure 6)")

    def work():
        robot = settings.load_robot()
        jm = load_joint_map(robot)
        slow = model.with_time_scale(settings.time_scale) if settings.time_scale != 1.0 else model
        pushes = settings.pushes if settings.pushes is not None else (default_push(slow, robot),)
        held = sum(p.t_end_s - p.t_start_s for p in pushes)  # the triggered run lasts as much longer: the same span
        exps = {policy: run_model_experiment(slow, robot=robot, joint_map=jm, pushes=tuple(pushes),
                                             control=settings.control(), policy=policy,
                                             settle_s=1.5 + (held if policy == "timed" else 0.0),
                                             with_indexed=policy == "timed" and not settings.quick)
                for policy in ("timed", "triggered")}
        return robot, jm, slow, exps

    res, fail = run_stage("simulate", work)
    if fail:
        sec.failure = fail
        return
    robot, jm, slow, exps = res
    exp = exps["timed"]
    push = exp.pushes[0]
    rms_deg = np.rad2deg(exp.tracking_rms_rad)
    switches = segment_switches_in(slow, push)
    sec.text(f"Robot {robot.name} ({robot.nv} joints, {robot.mass_kg:.1f} kg), fixed at the hip; the exercise "
             f"performed {settings.time_scale:g}x slower than recorded ({slow.duration_s:.1f} s), computed torque "
             f"(RNEA) at {settings.rate_hz:g} Hz with zero-order hold, plant integrated with ABA "
             f"({settings.plant_substeps} semi-implicit Euler substeps per period), PD gains Kp = {settings.kp:g} "
             f"1/s^2, Kd = {settings.kd:g} 1/s. Push: "
             f"{np.linalg.norm(push.force_n):g} N along {np.round(np.asarray(push.force_n) / np.linalg.norm(push.force_n), 3).tolist()} "
             f"on {push.frame} from {push.t_start_s:.2f} to {push.t_end_s:.2f} s"
             + (" (placed as the paper placed its push: the movement's segment switch at "
                f"{', '.join(f'{t:.2f}' for t in switches)} s falls 1.6 s after the onset, 0.9 s before the release; "
                "robots.experiment.mid_movement_push)" if settings.pushes is None else "")
             + (f"; sub-goal switches inside the push: {', '.join(f'{t:.2f}' for t in switches)} s" if switches
                and settings.pushes is not None else "") + ".")
    rows = [[d, f"{r:.4f}"] for d, r in zip(exp.free.dofs, rms_deg)]
    sec.table(["DOF", "tracking RMS without push [deg]"], rows)
    deflection, plan_step, real_step = release_jump(exp)
    sec.text(f"With the push the plan bends by up to {np.rad2deg(exp.plan_bend_rad):.1f} deg (the TFS waits for "
             "the arm). Both sub-goal policies: `timed` switches every piece at its recorded time, `triggered` hands "
             "over only once the arm tracks the plan again, so it performs the rest of the movement later. A piece "
             "that takes over while the arm follows the plan starts from the unperturbed plan's state at its switch, "
             f"the plan's displacement decaying, critically damped at {DEFAULT_REJOIN_RATE_PER_S:g} 1/s (tfs.rejoin): "
             "a chain of pieces started from a bent state would carry the bend into the rest of the movement. "
             "Recovery is measured against the unperturbed run delayed by the policy's delay (the shift that best "
             "explains the pushed run after the release, robots.recovery): within 1 deg of it within 1.5 s, every "
             "remaining sub-goal passed, the final posture within 0.5 deg of the goal. At the release the arm "
             f"springs back to the plan: the servo held it {np.rad2deg(deflection):.1f} deg off the plan under the "
             f"load, while the plan moves at most {np.rad2deg(plan_step):.2f} deg per control period (the real arm "
             f"{np.rad2deg(real_step):.2f} deg). Real-time factor of the pushed run: "
             f"{exp.pushed.real_time_factor:.0f}x.")
    sec.table(POLICY_HEADERS, policy_rows(exps))
    p6 = plot_figure6(exp, figdir / "figure6.png", triggered=exps["triggered"], switches_s=switches)
    sec.image(p6, "Figure 6: planned (dashed), adapted plan (blue) and real (red) trajectories with the push, "
                  "timed policy; green: real with the triggered policy; grey: the same push with a time-indexed "
                  "plan; vertical lines: the sub-goal switches inside the push; bottom: joint torques (timed)")
    ptq = plot_torques(exp, jm, figdir / "torques.png")
    sec.image(ptq, "Joint torques of the driven DOFs with their URDF effort limits (dashed)")
    times = [t for t in (0.0, push.t_start_s + 0.5 * (push.t_end_s - push.t_start_s), push.t_end_s,
                         exp.free.time_s[-1]) if t <= exp.free.time_s[-1]]
    k = [int(round(t * settings.rate_hz)) for t in times]
    k = [min(i, exp.free.q.shape[0] - 1) for i in k]
    post = {"no push": [(exp.free.time_s[i], exp.free.q[i]) for i in k],
            "push": [(exp.free.time_s[i], exp.pushed.q[i]) for i in k]}
    pp = plot_postures(robot, post, figdir / "postures.png",
                       title=f"{robot.name}: key postures without (black) and with (red) the push")
    sec.image(pp, "Key postures of the humanoid (front and side views), without and with the push")
    if settings.view3d:
        from .scenes3d import add_push_scenes

        add_push_scenes(sec, robot, exp)
