"""The Virtual Trainer in the demo report (paper §3.1, §4 item 5): a therapist's demonstration is the reference, a
patient's execution is scored against it, and the corrected demonstration (the reference exercise from the
patient's own start posture, by the start re-use of the movement model) is performed by the humanoid beside the
patient's execution.

The bundled pair is UI-PRMD m08 (standing shoulder extension) of subject 1: a correct repetition plays the
therapist, the same subject's deliberately incorrect repetition the patient. m08 rather than m07 (abduction):
the humanoid's shoulder is a Z (flexion), X (abduction), Y (rotation) chain of revolute joints, whose first and
last axes align at 90 deg of abduction; the abduction of m07 passes through it to 144 deg, where the forward
dynamics of the simulation diverge, while m08 stays below 50 deg (``docs/measurements/robots.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

THERAPIST = "m08_s01_e01_angles.txt.gz"
"""Bundled UI-PRMD m08 correct repetition: the therapist's demonstration."""
PATIENT = "m08_s01_e01_angles_inc.txt.gz"
"""Bundled UI-PRMD m08 incorrect repetition of the same subject: the patient's execution."""
SETTLE_S = 0.5
"""Hold after the movement's end in the humanoid runs [s]."""

__all__ = ["THERAPIST", "PATIENT", "TrainerDemo", "run_trainer_demo", "stage_trainer"]


@dataclass(frozen=True)
class TrainerDemo:
    """What :func:`run_trainer_demo` computed.

    Attributes
    ----------
    therapist, patient : Recording
        Arm and thorax (:data:`tfs.datasets.UI_PRMD_TRAINER_JOINTS`).
    reference : tfs.trainer.Reference
        From the therapist's demonstration.
    comparison : tfs.trainer.Comparison
        The patient's execution against it.
    model : MovementModel
        Fitted to the therapist's arm; ``corrected`` the same from the patient's start posture.
    robot : robots.models.Robot
        The humanoid.
    demo_run, patient_run : robots.control.SimulationResult
        The humanoid performing the corrected demonstration (TFS plan) and the patient's recorded arm angles
        (time-indexed).
    """

    therapist: object
    patient: object
    reference: object
    comparison: object
    model: object
    corrected: object
    robot: object
    demo_run: object
    patient_run: object


def run_trainer_demo(*, robot_name: str = "human", control=None, robot=None) -> TrainerDemo:
    """Score the bundled patient against the bundled therapist and run both on the humanoid.

    Parameters
    ----------
    robot_name : str
        Robot name or URDF path.
    control : robots.control.ControlSettings, optional
        Rate, gains and integration of the humanoid runs (default :data:`robots.control.DEFAULT_CONTROL`).
    robot : robots.models.Robot, optional
        The robot itself (e.g. the cylinder body scaled to the patient), instead of ``robot_name``.

    Returns
    -------
    TrainerDemo
        The recordings, the reference, the comparison, the models and the two humanoid runs.
    """
    from robots.control import DEFAULT_CONTROL, TimeIndexedPlanner, simulate
    from robots.experiment import TFSPlanner
    from robots.joint_map import load_joint_map
    from robots.models import load_robot

    from tfs import trainer as T
    from tfs.datasets import UI_PRMD_TRAINER_JOINTS, bundled, load_ui_prmd
    from tfs.model import fit_model
    from tfs.recording import ARM_DOFS_RIGHT

    joints = UI_PRMD_TRAINER_JOINTS["R"]
    therapist = load_ui_prmd(bundled(THERAPIST), joints=joints)
    patient = load_ui_prmd(bundled(PATIENT), joints=joints)
    reference = T.make_reference([therapist], name="m08 (shoulder extension)")
    comparison = T.compare(reference, patient)
    arm = ARM_DOFS_RIGHT
    model = fit_model(therapist.select(arm), source=str(bundled(THERAPIST)))
    corrected = model.with_start(patient.select(arm).angles_rad[0])
    control = DEFAULT_CONTROL if control is None else control
    rate_hz = control.rate_hz
    robot = load_robot(robot_name) if robot is None else robot
    jm = load_joint_map(robot).select(arm)
    demo_run = simulate(robot, jm, TFSPlanner(corrected, rate_hz=rate_hz), duration_s=corrected.duration_s + SETTLE_S,
                        control=control, q0=jm.to_q(corrected.start, robot.neutral()))
    # the recorded angles at the control rate (not-a-knot cubic spline: the episode may start while the arm moves,
    # so the start velocity is the data's, and the robot starts with it)
    theta = patient.select(arm).resample(rate_hz).angles_rad
    theta_d = np.gradient(theta, 1.0 / rate_hz, axis=0)
    patient_run = simulate(robot, jm, TimeIndexedPlanner(theta, theta_d, rate_hz=rate_hz),
                           duration_s=theta.shape[0] / rate_hz + SETTLE_S, control=control,
                           q0=jm.to_q(theta[0], robot.neutral()), qd0=jm.rate_to_v(theta_d[0]))
    return TrainerDemo(therapist=therapist, patient=patient, reference=reference, comparison=comparison, model=model,
                       corrected=corrected, robot=robot, demo_run=demo_run, patient_run=patient_run)


def _phases(run, duration_s: float) -> list[int]:
    """Control periods of the start, the apex (the trainer's cut between the way out and back, at the deepest
    minimum of the realised joint speed) and the end of the movement (``duration_s``, before the hold)."""
    from tfs import trainer as T

    n = min(int(round(duration_s * run.rate_hz)), run.qd_real.shape[0])
    return T.speed_minima_cuts(run.qd_real[:n], 2, run.rate_hz, min_segment_s=T.DEFAULT_TRAINER.min_segment_s,
                               where="humanoid run").tolist()


def plot_trainer_angles(demo: TrainerDemo, path: str | Path) -> Path:
    """Per arm DOF: the therapist's recording, the patient's, and the humanoid performing the corrected
    demonstration (plan dashed) [deg] over time from each movement's start."""
    from tfs.plotting import pyplot, save_figure

    plt = pyplot()
    run = demo.demo_run
    dofs = run.dofs
    fig, axes = plt.subplots(len(dofs), 1, figsize=(8, 1.9 * len(dofs)), sharex=True, squeeze=False)
    th, pa = demo.therapist.select(dofs), demo.patient.select(dofs)
    for d, ax in enumerate(axes[:, 0]):
        ax.plot(th.time_s - th.time_s[0], th.angles_deg[:, d], color="0.6", lw=2, label="therapist (reference)")
        ax.plot(pa.time_s - pa.time_s[0], pa.angles_deg[:, d], "r", lw=1.2, label="patient")
        ax.plot(run.time_s, np.rad2deg(run.q_desired[:, d]), "b--", lw=0.9, label="corrected demonstration: plan")
        ax.plot(run.time_s, np.rad2deg(run.q_real[:, d]), "b", lw=1.2, label="corrected demonstration: humanoid")
        ax.set_ylabel(f"{dofs[d].replace('_', ' ')}\n[deg]", fontsize=8)
    axes[0, 0].legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("time from the movement's start [s]")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def stage_trainer(report, figdir: Path, settings) -> None:
    """The Virtual Trainer section of the demo report (module docstring)."""
    from tfs import trainer as T

    from .document import run_stage
    from .robot_figures import plot_postures

    sec = report.section("The Virtual Trainer: a patient's execution scored, and the corrected demonstration")
    res, fail = run_stage("virtual trainer", lambda: run_trainer_demo(robot=settings.load_robot(),
                                                                      control=settings.control()))
    if fail:
        sec.failure = fail
        return
    demo = res
    cmp = demo.comparison
    sec.text(f"Reference: the therapist's demonstration ({THERAPIST}, UI-PRMD m08 standing shoulder extension, a "
             f"correct repetition), over {', '.join(demo.reference.joint_names)}. Patient: {PATIENT}, the same "
             f"subject's deliberately incorrect repetition. Score {cmp.score:.0f} / 100 ({cmp.method} deviation "
             f"{cmp.deviation:.2f}; a one-demonstration reference has only the spread floors of tfs.trainer, so "
             "every deviation is measured in those).")
    words = [[d.text, f"{d.z:+.1f}"] for d in cmp.deviations[:8]] or [["no deviation beyond twice the spread", ""]]
    sec.table(["what to correct", "z (spreads)"], words)
    pc = T.plot_comparison(demo.reference, cmp, figdir / "trainer_comparison.png")
    sec.image(pc, "The patient's execution (red) over the reference (the therapist's demonstration), per segment "
                  "in normalised time")
    run, prun = demo.demo_run, demo.patient_run
    rms = np.rad2deg(np.sqrt(np.mean(run.tracking_error ** 2, axis=0)))
    prms = np.rad2deg(np.sqrt(np.mean(prun.tracking_error ** 2, axis=0)))
    k_demo = _phases(run, demo.corrected.duration_s)
    k_pat = _phases(prun, prun.duration_s - SETTLE_S)
    i_apex = 1
    rows = [[d, f"{np.rad2deg(run.q_real[k_demo[i_apex], j]):.0f}", f"{np.rad2deg(prun.q_real[k_pat[i_apex], j]):.0f}",
             f"{rms[j]:.2f}", f"{prms[j]:.2f}"] for j, d in enumerate(run.dofs)]
    sec.text(f"Corrected demonstration: the movement model of the therapist's arm ({len(demo.model.segments)} "
             f"segments) started from the patient's start posture (MovementModel.with_start: same sub-goals, the "
             f"first segment remapped) and performed by {demo.robot.name} at {settings.rate_hz:g} Hz (computed "
             f"torque, RNEA); beside it the humanoid replays the patient's recorded arm angles (time-indexed). "
             f"Saturation: corrected {run.saturation.summary()}; patient {prun.saturation.summary()}.")
    sec.table(["DOF", "corrected at the apex [deg]", "patient at the apex [deg]",
               "humanoid tracking RMS, corrected [deg]", "humanoid tracking RMS, patient [deg]"], rows)
    post = {"corrected demonstration": [(run.time_s[k], run.q[k]) for k in k_demo],
            "patient": [(prun.time_s[k], prun.q[k]) for k in k_pat]}
    titles = [f"{name}\n(corrected {run.time_s[a]:.1f} s, patient {prun.time_s[b]:.1f} s)"
              for name, a, b in zip(("start", "apex", "end"), k_demo, k_pat)]
    pp = plot_postures(demo.robot, post, figdir / "trainer_postures.png", column_titles=titles,
                       title=f"{demo.robot.name}: the corrected demonstration (black) beside the patient (red)")
    sec.image(pp, "The humanoid performing the corrected demonstration (black) and the patient's execution (red) "
                  "at the start, the apex and the end (front and side views)")
    pa = plot_trainer_angles(demo, figdir / "trainer_angles.png")
    sec.image(pa, "Arm angles: the therapist (grey), the patient (red), the corrected demonstration planned "
                  "(blue dashed) and performed by the humanoid (blue)")
    if settings.view3d:
        from .scenes3d import add_trainer_scene

        add_trainer_scene(sec, demo)
