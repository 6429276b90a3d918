"""The main job: learn an exercise from a real recording, verify it, perform it on a humanoid, write a report.

``tfs demo`` runs :func:`run_demo` on the bundled default recording; ``tfs report MODEL.json`` runs the same
pipeline on a fitted model (:func:`run_report`). Every stage reports its progress; a failed stage is shown in the
report (which stage, and why) and makes the command exit non-zero, while the other stages still run.
"""

from __future__ import annotations

import hashlib
import platform
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tfs import __version__
from tfs.files import ensure_folder
from tfs.params import CONTROL_RATE_HZ, PAPER, SERVO_GAINS, TFSParams
from .document import Report, run_stage

__all__ = ["DemoSettings", "run_demo", "run_report", "OutputExistsError"]

DEFAULT_TIME_SCALE = 1.0
"""The demo performs the exercise at its recorded speed. The recorded drinking trial lasts 5.6 s, so the paper's
push window (5.0-7.5 s) covers the end of the last phase (hand home) and the final hold. Slowed down 2x, the push
falls mid-movement; with the timed policy the arm then rejoins the unperturbed run only when the plan's pieces
converge to their common sub-goal (measured: 3.9 s after release, against 0.4 s at the recorded speed)."""

DEMO_KP = SERVO_GAINS.kp_per_s2
DEMO_KD = SERVO_GAINS.kd_per_s
"""Computed-torque PD gains of the demo [1/s^2], [1/s]: :data:`tfs.params.SERVO_GAINS`, the ones ``tfs verify``
checks."""


class OutputExistsError(FileExistsError):
    """The output folder exists and --force was not given."""


@dataclass(frozen=True, kw_only=True)
class DemoSettings:
    """What a demo/report run does.

    Parameters
    ----------
    quick : bool
        CI variant: no time-indexed comparison run.
    robot : str
        Robot name or URDF path.
    pushes : tuple of robots.control.Push, optional
        The pushes; None: the paper's 80 N on the wrist.
    time_scale : float
        Execution slower (> 1) or faster (< 1) than recorded.
    rate_hz : float
        Control rate [Hz].
    plant_substeps : int
        Plant integration steps per control period.
    kp, kd : float
        PD gains [1/s^2], [1/s].
    command_line : str
        The command line, for the provenance.
    """

    quick: bool = False
    robot: str = "human"
    pushes: tuple | None = None
    time_scale: float = DEFAULT_TIME_SCALE
    rate_hz: float = CONTROL_RATE_HZ
    plant_substeps: int = 8
    kp: float = DEMO_KP
    kd: float = DEMO_KD
    command_line: str = field(default_factory=lambda: shlex.join(["tfs", *sys.argv[1:]]))

    def control(self):
        """The controller of the humanoid runs, as :class:`robots.control.ControlSettings`."""
        from robots.control import ControlSettings

        return ControlSettings(rate_hz=self.rate_hz, kp=self.kp, kd=self.kd, substeps=self.plant_substeps)


def prepare_output(out_dir: str | Path, *, force: bool) -> Path:
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise OutputExistsError(f"output folder {out} exists and is not empty; choose another with -o or pass "
                                "--force to overwrite it")
    ensure_folder(ensure_folder(out) / "figures")
    return out


def _versions() -> dict:
    import importlib.metadata as md

    out = {"tfs": __version__, "python": sys.version.split()[0], "platform": platform.platform()}
    for dist in ("casadi", "numpy", "scipy", "pin", "example-robot-data", "sympy", "drake", "matplotlib"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _fmt(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}g}"


# ---------------------------------------------------------------------------------------------------------------
# Stages. Each returns plain values; the caller adds them to the report.


def stage_paper_figures(report: Report, figdir: Path, params: TFSParams) -> None:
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
    from robots.experiment import PAPER_PUSH, run_model_experiment
    from robots.joint_map import load_joint_map
    from robots.models import load_robot
    from .robot_figures import plot_figure6, plot_postures, plot_torques

    sec = report.section("The humanoid: computed-torque control at 420 Hz, and the push (Figure 6)")

    def work():
        robot = load_robot(settings.robot)
        jm = load_joint_map(robot)
        slow = model.with_time_scale(settings.time_scale) if settings.time_scale != 1.0 else model
        pushes = settings.pushes
        if pushes is None:
            side = "left" if all(n.startswith("left_") for n in model.joint_names) else "right"
            pushes = (PAPER_PUSH(robot.hand_frames[0 if side == "right" else 1]),)
        exp = run_model_experiment(slow, robot=robot, joint_map=jm, pushes=tuple(pushes), control=settings.control(),
                                   with_indexed=not settings.quick)
        return robot, jm, slow, exp

    res, fail = run_stage("simulate", work)
    if fail:
        sec.failure = fail
        return
    robot, jm, slow, exp = res
    push = exp.pushes[0]
    rms_deg = np.rad2deg(exp.tracking_rms_rad)
    rec_t = exp.recovery_time_s()
    sec.text(f"Robot {robot.name} ({robot.nv} joints, {robot.mass_kg:.1f} kg), fixed at the hip; the exercise "
             f"performed {settings.time_scale:g}x slower than recorded ({slow.duration_s:.1f} s), computed torque "
             f"(RNEA) at {settings.rate_hz:g} Hz with zero-order hold, plant integrated with ABA "
             f"({settings.plant_substeps} semi-implicit Euler substeps per period), PD gains Kp = {settings.kp:g} "
             f"1/s^2, Kd = {settings.kd:g} 1/s. Push: "
             f"{np.linalg.norm(push.force_n):g} N along {np.round(np.asarray(push.force_n) / np.linalg.norm(push.force_n), 3).tolist()} "
             f"on {push.frame} from {push.t_start_s:g} to {push.t_end_s:g} s.")
    rows = [[d, f"{r:.4f}"] for d, r in zip(exp.free.dofs, rms_deg)]
    sec.table(["DOF", "tracking RMS without push [deg]"], rows)
    sec.text(f"With the push the plan bends by up to {np.rad2deg(exp.plan_bend_rad):.1f} deg (the TFS waits for "
             f"the arm); every DOF is back within 1 deg of the unperturbed run "
             f"{rec_t:.2f} s after release. Peak |torque| / effort limit over every joint: "
             f"{exp.peak_torque_ratio():.2f}. Saturation: {exp.pushed.saturation.summary()}. "
             f"Real-time factor of the pushed run: {exp.pushed.real_time_factor:.0f}x.")
    p6 = plot_figure6(exp, figdir / "figure6.png")
    sec.image(p6, "Figure 6: planned (dashed), adapted plan (blue) and real (red) trajectories with the push; "
                  "grey: the same push with a time-indexed plan; bottom: joint torques")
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


# ---------------------------------------------------------------------------------------------------------------


def run_demo(out_dir: str | Path, *, settings: DemoSettings = DemoSettings(), force: bool = False,
             recording_path: str | Path | None = None, log=print) -> tuple[Path, list]:
    """Run the whole job on the bundled default recording (or ``recording_path``); returns (report.html, failures)."""
    from tfs.datasets import BUNDLED_DEFAULT, bundled, load_recording

    out = prepare_output(out_dir, force=force)
    figdir = out / "figures"
    params = PAPER
    t_start = time.perf_counter()
    report = Report("TFS verification report: " + (Path(recording_path).name if recording_path else BUNDLED_DEFAULT))
    path = Path(recording_path) if recording_path else bundled()
    intro = report.section("What this is")
    rec, fail = run_stage("load recording", lambda: load_recording(path))
    if fail:
        intro.failure = fail
        model = None
    else:
        intro.text(f"A real recorded arm movement ({path.name}: {rec.n_samples} samples at {rec.rate_hz:.0f} Hz, "
                   f"{rec.duration_s:.2f} s, DOFs {', '.join(rec.joint_names)}) is learned as a sequence of TFS "
                   "segments (Ijspeert, Nakanishi & Schaal 2001), its stability claims are checked, and it is "
                   f"performed by a computed-torque humanoid at {settings.rate_hz:g} Hz without and with a push.")
        model = stage_model(report, figdir, rec, params, out_dir=out)
    return _finish(report, out, settings, params, model, path, t_start, log, figure2=True, trainer=True)


def run_report(model_path: str | Path | None, out_dir: str | Path, *, settings: DemoSettings = DemoSettings(),
               force: bool = False, log=print) -> tuple[Path, list]:
    """The verification report of a fitted model file (or, with ``model_path=None``, of the paper's parameters
    alone: Figures 1-3 and the claims). Returns (report.html, failures)."""
    out = prepare_output(out_dir, force=force)
    figdir = out / "figures"
    t_start = time.perf_counter()
    params = PAPER
    model = None
    path = None
    if model_path is None:
        report = Report("TFS verification report: the paper's parameters")
        report.section("What this is").text(
            "The primitives of Ijspeert, Nakanishi & Schaal (2001) with the paper's parameters: Figures 1-3 "
            "computed by the running code, and the paper's stability claims (and the ones it missed) checked.")
    else:
        from tfs.model import load_model

        path = Path(model_path)
        report = Report(f"TFS verification report: {path.name}")
        intro = report.section("What this is")
        model, fail = run_stage("load model", lambda: load_model(path))
        if fail:
            intro.failure = fail
        else:
            params = model.params
            n_pieces = sum(len(dof) for seg in model.segments for dof in seg.pieces)
            intro.text(f"Movement model {path.name}: {len(model.segments)} segments, {n_pieces} pieces, DOFs "
                       f"{', '.join(model.joint_names)}, {model.duration_s:.2f} s; source "
                       f"{model.provenance.get('source', 'not recorded')}.")
            _model_recording_section(report, figdir, model, params, out)
    return _finish(report, out, settings, params, model, path, t_start, log, figure2=False)


def _finish(report: Report, out: Path, settings: DemoSettings, params: TFSParams, model, path, t_start: float, log,
            *, figure2: bool, trainer: bool = False) -> tuple[Path, list]:
    """The stages every report shares (paper figures, claims, humanoid), the demo's Virtual Trainer
    (``trainer``), provenance, and the files."""
    figdir = out / "figures"
    stage_paper_figures(report, figdir, params)
    if figure2:
        stage_figure2(report, figdir, params)
    stage_proofs(report, params, model)
    if model is not None:
        stage_robot(report, figdir, model, settings)
    if trainer:
        from .virtual_trainer import stage_trainer

        stage_trainer(report, figdir, settings)
    _provenance(report, settings, params, path, time.perf_counter() - t_start)
    html_path, _ = report.write(out)
    log(f"report: {html_path}")
    return html_path, report.failures


def _model_recording_section(report: Report, figdir: Path, model, params: TFSParams, out: Path) -> None:
    """Fit error and Figure 5 against the model's source recording, when it can be found."""
    from tfs.datasets import load_recording

    source = model.provenance.get("source")
    sec = report.section("The movement model against its recording")
    if not source or not Path(source).is_file():
        sec.text(f"The source recording ({source or 'not recorded'}) is not available here: no fit-error table.")
        return
    rec, fail = run_stage("load source recording", lambda: load_recording(source))
    if fail:
        sec.failure = fail
        return
    report.sections.remove(sec)
    stage_model(report, figdir, rec, params, out_dir=out, model=model)


def _provenance(report: Report, settings: DemoSettings, params: TFSParams, path: Path | None, wall_s: float) -> None:
    sec = report.section("What this run used")
    rows = [["command line", settings.command_line], ["wall time", f"{wall_s:.1f} s"],
            ["mode", "quick" if settings.quick else "full"]]
    if path is not None:
        rows.append(["recording", f"{path.name} (sha256 {hashlib.sha256(Path(path).read_bytes()).hexdigest()})"])
    rows += [[f"param {k}", v] for k, v in params.to_dict().items()]
    rows += [[f"version {k}", v] for k, v in _versions().items()]
    sec.table(["item", "value"], rows)
