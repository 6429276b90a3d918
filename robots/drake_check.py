"""Independent check of the dynamics: Pinocchio's RNEA against Drake's MultibodyPlant on the same URDF.

Drake parses the URDF itself, the robot's root link is welded to the world (as Pinocchio's fixed base), the
joints are matched by name (Drake orders its coordinates differently), and the gravity vector is set to the
robot's (Drake's default is -Z; human.urdf needs -Y). Drake's ``CalcInverseDynamics`` gives
M(q) qdd + C(q, qd) qd without gravity, and ``CalcGravityGeneralizedForces`` gives tau_g = -g(q), so

    rnea(q, qd, qdd) = CalcInverseDynamics(q, qd, qdd) - CalcGravityGeneralizedForces(q) + armature * qdd,

the last term being the rotor inertia the robot adds to chains of massless links (``RobotSpec.regularised_chains``;
the URDF, which Drake reads, has none).

Drake is imported lazily (``pip install drake``); the rest of ``robots`` works without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots.models import Robot, RobotError

__all__ = ["DrakeModel", "InverseDynamicsComparison", "compare_inverse_dynamics", "drake_available",
           "drake_model"]


def drake_available() -> bool:
    """Whether ``pydrake`` can be imported."""
    try:
        import pydrake.multibody.plant  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True, kw_only=True, eq=False)
class DrakeModel:
    """A finalized Drake plant for a :class:`Robot` and the map of its coordinates.

    Attributes
    ----------
    plant : pydrake MultibodyPlant
        Continuous-time, root welded, gravity = robot.gravity.
    context : pydrake Context
        Scratch context (not thread-safe).
    q_index : ndarray of int, shape (nv,)
        Drake position index of Pinocchio coordinate i.
    v_index : ndarray of int, shape (nv,)
        Drake velocity index of Pinocchio coordinate i.
    """

    plant: object
    context: object
    q_index: np.ndarray
    v_index: np.ndarray


_CACHE: dict[int, DrakeModel] = {}


def _drake_urdf_text(path) -> str:
    """The URDF text, minus ``<mimic>`` tags on fixed joints (meaningless there; Drake rejects them, e.g. Talos'
    gripper). Nothing else changes."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(path)
    changed = False
    for joint in tree.getroot().findall("joint"):
        if joint.get("type") == "fixed":
            for mimic in joint.findall("mimic"):
                joint.remove(mimic)
                changed = True
    return ET.tostring(tree.getroot(), encoding="unicode") if changed else open(path).read()


def drake_model(robot: Robot) -> DrakeModel:
    """Build (once per robot value) the Drake plant of ``robot``'s URDF.

    Raises
    ------
    RobotError
        Drake is not installed, Drake cannot parse the URDF, or a Pinocchio joint has no Drake twin.
    """
    cached = _CACHE.get(id(robot))
    if cached is not None:
        return cached
    try:
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant
    except ImportError as exc:
        raise RobotError("Drake is not installed (`pip install drake`); the cross-check needs pydrake") from exc
    from robots.models import example_robot_data_dir

    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    share = example_robot_data_dir().parent.parent  # cmeel.prefix/share: package://example-robot-data/...
    parser.package_map().Add("example-robot-data", str(share / "example-robot-data"))
    try:
        (instance,) = parser.AddModelsFromString(_drake_urdf_text(robot.urdf_path), "urdf")
    except Exception as exc:  # Drake raises RuntimeError with the parser's message
        raise RobotError(f"Drake cannot parse {robot.urdf_path}: {exc}") from exc
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(robot.root_link, instance))
    plant.mutable_gravity_field().set_gravity_vector(np.asarray(robot.gravity, dtype=float))
    plant.Finalize()
    if plant.num_positions() != robot.nq or plant.num_velocities() != robot.nv:
        raise RobotError(f"Drake sees nq = {plant.num_positions()}, nv = {plant.num_velocities()} for "
                         f"{robot.urdf_path}; Pinocchio sees {robot.nq}, {robot.nv}")
    q_index, v_index = [], []
    for name in robot.joint_names:
        if not plant.HasJointNamed(name, instance):
            raise RobotError(f"Drake has no joint {name!r} in {robot.urdf_path}")
        joint = plant.GetJointByName(name, instance)
        q_index.append(joint.position_start())
        v_index.append(joint.velocity_start())
    model = DrakeModel(plant=plant, context=plant.CreateDefaultContext(), q_index=np.array(q_index),
                       v_index=np.array(v_index))
    _CACHE[id(robot)] = model
    return model


@dataclass(frozen=True, kw_only=True, eq=False)
class InverseDynamicsComparison:
    """Pinocchio vs Drake inverse dynamics at one state.

    Attributes
    ----------
    tau_pinocchio, tau_drake : ndarray, shape (nv,)
        Joint torques in Pinocchio's order [N m].
    max_abs_diff_nm : float
        Max |tau_pinocchio - tau_drake| [N m].
    max_abs_tau_nm : float
        Max |tau_pinocchio| [N m] (scale for a relative tolerance).
    """

    tau_pinocchio: np.ndarray
    tau_drake: np.ndarray
    max_abs_diff_nm: float
    max_abs_tau_nm: float


def compare_inverse_dynamics(robot: Robot, q, qd, qdd) -> InverseDynamicsComparison:
    """Inverse dynamics of ``robot`` at (q, qd, qdd) by Pinocchio's RNEA and by Drake.

    Parameters
    ----------
    robot : Robot
    q, qd, qdd : array-like, shape (nv,)
        Pinocchio order [rad], [rad/s], [rad/s^2].

    Returns
    -------
    InverseDynamicsComparison
    """
    q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    for name, a in (("q", q), ("qd", qd), ("qdd", qdd)):
        if a.shape != (robot.nv,):
            raise RobotError(f"{name} must have shape ({robot.nv},), got {a.shape}")
    dm = drake_model(robot)
    from pydrake.multibody.tree import MultibodyForces

    plant, ctx = dm.plant, dm.context
    qq = np.zeros(robot.nq)
    vv = np.zeros(robot.nv)
    aa = np.zeros(robot.nv)
    qq[dm.q_index] = q
    vv[dm.v_index] = qd
    aa[dm.v_index] = qdd
    plant.SetPositions(ctx, qq)
    plant.SetVelocities(ctx, vv)
    tau_d = plant.CalcInverseDynamics(ctx, aa, MultibodyForces(plant)) - plant.CalcGravityGeneralizedForces(ctx)
    tau_drake = tau_d[dm.v_index] + np.asarray(robot.model.armature) * np.asarray(qdd, dtype=float)
    tau_pin = pin.rnea(robot.model, robot.model.createData(), q, qd, qdd)
    return InverseDynamicsComparison(tau_pinocchio=tau_pin, tau_drake=tau_drake,
                                     max_abs_diff_nm=float(np.max(np.abs(tau_pin - tau_drake))),
                                     max_abs_tau_nm=float(np.max(np.abs(tau_pin))))
