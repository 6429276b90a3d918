"""Computed-torque control of a fixed-base robot at a fixed control rate (paper §3.2).

Every control period :math:`\\Delta t = 1 / f` (:data:`tfs.params.CONTROL_RATE_HZ`, 420 Hz in the paper) the plan
source sees the realised angles :math:`\\theta_R` of the driven DOFs and returns the desired angles, velocities
and accelerations; the controller computes

.. math::

    a_{ref} &= \\ddot\\theta_d + K_d (\\dot\\theta_d - \\dot q) + K_p (\\theta_d - q)
        \\quad \\text{(driven joints, URDF coordinates)} \\\\
    a_{ref} &= K_d (0 - \\dot q) + K_p (q_0 - q) \\quad \\text{(every other joint holds its initial posture)} \\\\
    \\tau &= \\mathrm{rnea}(q, \\dot q, a_{ref}) \\quad \\text{(Pinocchio's recursive Newton-Euler)}

clips :math:`\\tau` at the torque limits (URDF efforts by default; peaks and time saturated are reported) and holds
it over the period (zero-order hold). The plant is the same rigid-body model, integrated with forward dynamics
(``pinocchio.aba``, external pushes as ``fext``) in ``substeps`` steps per period, by semi-implicit Euler (the
default, first order, symplectic) or RK4 (:mod:`robots.control.plant`). The gains default to
:data:`tfs.params.SERVO_GAINS`, the ones ``tfs verify`` checks.

Without a push and without saturation, ``aba(q, qd, rnea(q, qd, a_ref)) = a_ref`` exactly (forward dynamics undoes
inverse dynamics at the same state), so the first substep of a period uses :math:`\\ddot q = a_{ref}` and skips the
aba call (``ControlSettings.skip_redundant_aba``). Joint position limits are not simulated (the model has no
joint-limit contact); torque limits are. Accuracy and speed measurements: ``docs/measurements/robots.md``.

Modules
-------
loop
    :func:`simulate` and its :class:`ControlSettings`.
plans
    The :class:`PlanSource` protocol, :class:`TimeIndexedPlanner`, :class:`HoldPlanner`.
plant
    :class:`Push`, the forward dynamics and the integrators (:class:`Plant`, :func:`integrate_held_torque`).
results
    :class:`SimulationResult`, :class:`SaturationReport`, the run's errors and warnings.
"""

from .loop import DEFAULT_CONTROL, ControlSettings, simulate
from .plans import HoldPlanner, PlanSource, TimeIndexedPlanner
from .plant import INTEGRATORS, Plant, Push, external_forces, integrate_held_torque, semi_implicit_euler_step
from .results import PlantDivergedError, SaturationReport, SimulationResult, TorqueSaturationWarning

__all__ = [
    "ControlSettings",
    "DEFAULT_CONTROL",
    "HoldPlanner",
    "INTEGRATORS",
    "PlanSource",
    "Plant",
    "PlantDivergedError",
    "Push",
    "SaturationReport",
    "SimulationResult",
    "TimeIndexedPlanner",
    "TorqueSaturationWarning",
    "external_forces",
    "integrate_held_torque",
    "semi_implicit_euler_step",
    "simulate",
]
