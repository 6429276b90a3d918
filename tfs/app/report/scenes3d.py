"""The animated 3D views of the report: the humanoid's runs played in MeshCat (:mod:`robots.scene3d`).

Three views, each with play/pause, a time slider and a legend, inside the self-contained HTML report (an
``<iframe srcdoc>`` each; MeshCat's viewer bundle and the URDF's meshes are written once for all of them): the
free run, the pushed run (the push as an arrow while it acts, the time-indexed plan's run under the same push as a
translucent ghost of the moving limbs), and the Virtual Trainer's corrected demonstration beside the patient's
own execution. The 2D figures stay, for the Markdown twin. Where the view cannot be drawn (meshcat-python not
installed, a robot without meshes) the section says why, and the report is otherwise the same.
"""

from __future__ import annotations

from robots.models import RobotError

from .document import run_stage

__all__ = ["add_push_scenes", "add_run_scene", "add_trainer_scene"]

_COLOR_ROBOT = 0xD8C8B0
_COLOR_GHOST = 0x2F6FDF
_COLOR_PATIENT = 0xD86A5A
_GHOST_OPACITY = 0.35
_TRAINER_SPACING_M = 1.0
"""Distance between the two humanoids of the Virtual Trainer's view [m]."""

_visuals_cache: dict = {}


def _visuals(robot):
    from robots.scene3d import robot_visuals

    key = (robot.name, str(robot.urdf_path))
    if key not in _visuals_cache:
        _visuals_cache[key] = robot_visuals(robot)
    return _visuals_cache[key]


def _add(sec, name: str, build) -> None:
    """Run ``build`` (returning ``[(embed, caption), ...]``) as a stage; add the views, or say why they are
    missing. A view that cannot be drawn here is a note; a failure of the code that draws it fails the stage."""
    from robots.scene3d import ViewUnavailableError

    def work():
        try:
            return build(), None
        except (ViewUnavailableError, RobotError) as exc:
            return [], str(exc)

    res, fail = run_stage(name, work)
    if fail:
        if sec.failure is None:
            sec.failure = fail
        sec.text(f"3D view missing: the stage that draws it failed ({fail.error}).")
        return
    views, why = res
    if why:
        sec.text(f"3D view missing: {why}. The 2D figures above show the same runs.")
    for embed, caption in views:
        sec.embed(embed.html, caption, embed.assets)


def _frames(run, fps: float) -> int:
    from robots.scene3d import frame_indices

    return frame_indices(run.q.shape[0], run.rate_hz, fps).size


def add_push_scenes(sec, robot, exp) -> None:
    """Add the free and the pushed runs of the push experiment ``exp`` as 3D views to ``sec``.

    Parameters
    ----------
    sec : Section
        The humanoid's section.
    robot : robots.models.Robot
        The robot of the runs.
    exp : robots.experiment.PushExperiment
        The runs (its ``indexed`` run, when there is one, is the ghost of the pushed view).
    """
    def build():
        from robots.scene3d import FRAME_RATE_HZ, Scene, actor, push_arrow, scene_embed

        vis = _visuals(robot)
        free, pushed = exp.free, exp.pushed
        n = _frames(free, FRAME_RATE_HZ)
        s1 = Scene(title="Without push: the TFS plan performed", fps=FRAME_RATE_HZ, n_frames=n,
                   actors=(actor("free", f"{robot.name}, TFS plan, computed torque at {free.rate_hz:g} Hz", vis,
                                 free.q, rate_hz=free.rate_hz, color=_COLOR_ROBOT),))
        n = _frames(pushed, FRAME_RATE_HZ)
        actors = [actor("pushed", "pushed, TFS plan fed the real angles", vis, pushed.q, rate_hz=pushed.rate_hz,
                        n_frames=n, color=_COLOR_ROBOT)]
        if exp.indexed is not None:
            actors.append(actor("ghost", "ghost: time-indexed plan under the same push", vis, exp.indexed.q,
                                rate_hz=exp.indexed.rate_hz, n_frames=n, color=_COLOR_GHOST,
                                opacity=_GHOST_OPACITY, moving_only=True))
        arrows = tuple(push_arrow("pushed", robot, p, pushed.q, rate_hz=pushed.rate_hz, n_frames=n)
                       for p in exp.pushes)
        s2 = Scene(title="With the push", fps=FRAME_RATE_HZ, n_frames=n, actors=tuple(actors), arrows=arrows)
        ghost = ("; translucent blue: the time-indexed plan under the same push" if exp.indexed is not None
                 else "; no time-indexed run in this mode, so no ghost")
        return [(scene_embed(s1, "tfs3d-scene-free"), f"3D: the humanoid performing the exercise without push "
                 f"({FRAME_RATE_HZ:g} frames/s of the {free.rate_hz:g} Hz run; drag to turn the view)"),
                (scene_embed(s2, "tfs3d-scene-pushed"), "3D: the same with the push (red arrow, while it acts)"
                 + ghost)]

    _add(sec, "3d view: humanoid runs", build)


def add_run_scene(sec, robot, run, scene_id: str, caption: str) -> None:
    """Add one run of ``robot`` as a 3D view to ``sec``.

    Parameters
    ----------
    sec : Section
        The section.
    robot : robots.models.Robot
        The robot of the run.
    run : robots.control.SimulationResult
        The run.
    scene_id : str
        The view's HTML id (unique in the report).
    caption : str
        The caption under the view.
    """
    def build():
        from robots.scene3d import FRAME_RATE_HZ, Scene, actor, scene_embed

        n = _frames(run, FRAME_RATE_HZ)
        scene = Scene(title=caption, fps=FRAME_RATE_HZ, n_frames=n, actors=(
            actor("run", f"{robot.name}, computed torque at {run.rate_hz:g} Hz", _visuals(robot), run.q,
                  rate_hz=run.rate_hz, color=_COLOR_ROBOT),))
        return [(scene_embed(scene, scene_id), f"{caption} ({FRAME_RATE_HZ:g} frames/s; drag to turn the view)")]

    _add(sec, f"3d view: {scene_id.removeprefix('tfs3d-scene-').replace('-', ' ')}", build)


def add_trainer_scene(sec, demo) -> None:
    """Add the Virtual Trainer's corrected demonstration beside the patient's execution as a 3D view to ``sec``.

    Parameters
    ----------
    sec : Section
        The Virtual Trainer's section.
    demo : TrainerDemo
        Its humanoid runs (:func:`tfs.app.report.virtual_trainer.run_trainer_demo`).
    """
    def build():
        from robots.scene3d import FRAME_RATE_HZ, Scene, actor, scene_embed

        vis = _visuals(demo.robot)
        run, prun = demo.demo_run, demo.patient_run
        n = max(_frames(run, FRAME_RATE_HZ), _frames(prun, FRAME_RATE_HZ))
        half = 0.5 * _TRAINER_SPACING_M
        scene = Scene(title="Virtual Trainer", fps=FRAME_RATE_HZ, n_frames=n, actors=(
            actor("corrected", "corrected demonstration (TFS plan from the patient's start)", vis, run.q,
                  rate_hz=run.rate_hz, n_frames=n, color=_COLOR_ROBOT, offset_m=(0.0, -half, 0.0)),
            actor("patient", "the patient's execution (recorded angles)", vis, prun.q, rate_hz=prun.rate_hz,
                  n_frames=n, color=_COLOR_PATIENT, offset_m=(0.0, half, 0.0))))
        return [(scene_embed(scene, "tfs3d-scene-trainer"), "3D: the corrected demonstration (left of the view) "
                 "beside the patient's own execution (right, red), both performed by the humanoid")]

    _add(sec, "3d view: virtual trainer", build)
