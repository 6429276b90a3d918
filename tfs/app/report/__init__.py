"""The demo and the verification report: the pipeline that fits a recording, checks the stability claims, drives
the humanoid and writes one HTML page with its Markdown twin.

Modules
-------
demo
    :class:`DemoSettings`, :func:`run_demo`, :func:`run_report` and the provenance.
stages
    The sections every report shares: Figures 1-3, the stability claims, the movement model, the humanoid.
virtual_trainer
    The Virtual Trainer section: a patient's execution scored and the corrected demonstration on the humanoid.
document
    :class:`Report`, its sections and :func:`run_stage` (a failed stage is shown, never silently omitted).
robot_figures
    Figure 6, the joint torques and the key postures of the humanoid (they need :mod:`robots`).
model_figures
    Figure 5, a fitted model replayed against its recording.
scenes3d
    The animated 3D views of the humanoid's runs (:mod:`robots.scene3d`), or why they are missing.

The figures that need only the maths core (Figures 1-3) stay in :mod:`tfs.figures`.
"""

from .demo import DemoSettings, OutputExistsError, ReportRun, run_demo, run_report
from .document import Report, Section, StageFailure, run_stage

__all__ = ["DemoSettings", "OutputExistsError", "Report", "ReportRun", "Section",
           "StageFailure", "run_demo", "run_report", "run_stage"]
