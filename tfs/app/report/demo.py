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

from tfs import __version__
from tfs.files import ensure_folder
from tfs.params import CONTROL_RATE_HZ, PAPER, SERVO_GAINS, TFSParams

from .document import Report, StageFailure, run_stage
from .stages import stage_figure2, stage_model, stage_paper_figures, stage_proofs, stage_robot

__all__ = ["DemoSettings", "ReportRun", "run_demo", "run_report", "OutputExistsError"]

DEFAULT_TIME_SCALE = 1.0
"""The demo performs the exercise at its recorded speed; the push is placed over one of its segment switches
(:func:`robots.experiment.mid_movement_push`), as the paper's 5.0-7.5 s push was over its switch at 6.6 s
(measurements: ``docs/measurements/robots.md``)."""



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
    body : tuple of float, optional
        ``(height_m, mass_kg)``: the cylinder body of :mod:`robots.body` scaled to that person instead of
        ``robot``.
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
    view3d : bool
        Animated 3D views of the humanoid's runs in the HTML report (they need meshcat-python).
    """

    quick: bool = False
    robot: str = "human"
    body: tuple | None = None
    pushes: tuple | None = None
    time_scale: float = DEFAULT_TIME_SCALE
    rate_hz: float = CONTROL_RATE_HZ
    plant_substeps: int = 8
    kp: float = SERVO_GAINS.kp_per_s2  # the gains tfs verify checks [1/s^2]
    kd: float = SERVO_GAINS.kd_per_s  # [1/s]
    command_line: str = field(default_factory=lambda: shlex.join(["tfs", *sys.argv[1:]]))
    view3d: bool = True

    def load_robot(self):
        """The humanoid of the runs: ``body`` when given, else ``robot``.

        Returns
        -------
        robots.models.Robot
            The robot, fixed at its root.
        """
        from robots.models import load_body, load_robot

        if self.body is not None:
            return load_body(height_m=self.body[0], mass_kg=self.body[1])
        return load_robot(self.robot)

    def control(self):
        """The controller of the humanoid runs, as :class:`robots.control.ControlSettings`."""
        from robots.control import ControlSettings

        return ControlSettings(rate_hz=self.rate_hz, kp=self.kp, kd=self.kd, substeps=self.plant_substeps)


@dataclass(frozen=True)
class ReportRun:
    """What :func:`run_demo` and :func:`run_report` produced.

    Parameters
    ----------
    html_path : Path
        The HTML report (``report.md``, ``model.json`` and ``figures/`` lie beside it).
    failures : tuple of StageFailure
        The stages that failed (shown in the report too); empty when every stage ran.
    """

    html_path: Path
    failures: tuple[StageFailure, ...]


def prepare_output(out_dir: str | Path, *, force: bool) -> Path:
    """The report folder ``out_dir``, created with its ``figures/`` subfolder.

    Parameters
    ----------
    out_dir : str or Path
        The report folder.
    force : bool
        Write into a non-empty folder (its files are overwritten).

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    OutputExistsError
        When ``out_dir`` is not empty and ``force`` is not given.
    """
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


# ---------------------------------------------------------------------------------------------------------------


def run_demo(out_dir: str | Path, *, settings: DemoSettings = DemoSettings(), force: bool = False,
             recording_path: str | Path | None = None, log=print) -> ReportRun:
    """Run the whole job on the bundled default recording (or ``recording_path``).

    Parameters
    ----------
    out_dir : str or Path
        The report folder (``report.html``, ``report.md``, ``model.json``, ``figures/``).
    settings : DemoSettings
        What the run does.
    force : bool
        Overwrite a non-empty ``out_dir``.
    recording_path : str or Path, optional
        Another recording instead of the bundled default.
    log : callable(str)
        Where the path of the report is announced.

    Returns
    -------
    ReportRun
        The HTML report's path and the stages that failed.

    Raises
    ------
    OutputExistsError
        When ``out_dir`` is not empty and ``force`` is not given.
    """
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
               force: bool = False, log=print) -> ReportRun:
    """The verification report of a fitted model file, or of the paper's parameters alone.

    Parameters
    ----------
    model_path : str or Path, optional
        The model (JSON); None: the paper's parameters alone (Figures 1-3 and the claims).
    out_dir : str or Path
        The report folder.
    settings : DemoSettings
        What the run does.
    force : bool
        Overwrite a non-empty ``out_dir``.
    log : callable(str)
        Where the path of the report is announced.

    Returns
    -------
    ReportRun
        The HTML report's path and the stages that failed.
    """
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
            *, figure2: bool, trainer: bool = False) -> ReportRun:
    """The stages every report shares (paper figures, claims, humanoid), the demo's whole-body exercise and
    Virtual Trainer (``trainer``), provenance, and the files."""
    figdir = out / "figures"
    stage_paper_figures(report, figdir, params)
    if figure2:
        stage_figure2(report, figdir, params)
    stage_proofs(report, params, model)
    if model is not None:
        stage_robot(report, figdir, model, settings)
    if model is not None and trainer:
        from .obstacle import stage_obstacle

        stage_obstacle(report, figdir, model, settings)
    if trainer:
        from .virtual_trainer import stage_trainer
        from .whole_body import stage_whole_body

        stage_whole_body(report, figdir, settings)
        stage_trainer(report, figdir, settings)
    _provenance(report, settings, params, path, time.perf_counter() - t_start)
    html_path, _ = report.write(out)
    log(f"report: {html_path}")
    return ReportRun(html_path=html_path, failures=tuple(report.failures))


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
