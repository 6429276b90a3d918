"""Robot models for the replay experiments (paper §3.2, DESIGN §5).

A :class:`Robot` is an immutable value: a Pinocchio ``Model`` (kinematics and inertias only, no geometry), the
gravity vector it was built with, the URDF effort limits and the joint names. Scratch ``Data`` is created by the
algorithms that need it (``robot.model.createData()``), in Pinocchio's model/data style; never mutate
``robot.model``.

Named robots come from example-robot-data (pip ``example-robot-data``); the default, ``'human'``, is its
``human_36dof_ISB_model`` fixed at the pelvis (no free-flyer), with gravity along -Y because the model follows
the ISB convention (Y up, X anterior, Z to the right). The other humanoids follow ROS REP-103 (Z up), gravity -Z.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.body import WATER_DENSITY_KG_M3, check_body_size, write_body_urdf

__all__ = [
    "GRAVITY_MPS2",
    "ROBOTS",
    "Robot",
    "RobotError",
    "RobotSpec",
    "available_robots",
    "example_robot_data_dir",
    "load_body",
    "load_robot",
]

GRAVITY_MPS2 = 9.81  # standard gravity used by every named robot [m/s^2]


class RobotError(ValueError):
    """A robot, URDF, frame or joint that cannot be used; the message says what was expected."""


@dataclass(frozen=True, kw_only=True)
class RobotSpec:
    """Where a named robot lives and how it is loaded.

    Attributes
    ----------
    urdf : str
        Path relative to example-robot-data's ``robots/`` folder (or absolute, or ``generated:`` for
        the cylinder body of :mod:`robots.body`).
    root_link : str
        The link fixed to the world (the URDF root; no free-flyer is added).
    gravity : tuple of 3 floats
        Gravity in the world frame [m/s^2].
    hand_frames : tuple (right, left)
        Frames at the wrists, used for pushes and the sign checks.
    regularised_chains : tuple of tuples of joint names
        Chains of intersecting joints joined by massless links (a ball joint written as three hinges). When the
        first and last axes align (human.urdf's shoulder Z-X-Y at 90 deg abduction) the joint-space inertia is
        singular and forward dynamics return NaN. Each joint of such a chain gets an armature (a rotor inertia
        added to the diagonal of the inertia matrix, ``model.armature``; RNEA and ABA both use it) equal to the
        smallest principal moment of inertia of the chain's distal body (for the shoulder: the upper arm about its
        long axis, 0.0027 kg m^2), the inertia the massless links would carry if they were part of that body.
    """

    urdf: str
    root_link: str
    gravity: tuple[float, float, float]
    hand_frames: tuple[str, str]
    description: str = ""
    regularised_chains: tuple[tuple[str, ...], ...] = ()


_G_Y = (0.0, -GRAVITY_MPS2, 0.0)
_G_Z = (0.0, 0.0, -GRAVITY_MPS2)

#: Named robots. Every one parses with ``pinocchio.buildModelFromUrdf`` without a free-flyer (nq == nv, revolute
#: joints only) and has a right arm with shoulder and elbow joints (checked by tests/robots/test_robots.py).
ROBOTS: dict[str, RobotSpec] = {
    "human": RobotSpec(
        urdf="human_description/robots/human.urdf",
        root_link="middle_pelvis",
        gravity=_G_Y,
        hand_frames=("right_hand", "left_hand"),
        description="human_36dof_ISB_model, 36 revolute joints, 74.7 kg, ISB axes (Y up)",
        regularised_chains=tuple((f"{s}_shoulder_Z", f"{s}_shoulder_X", f"{s}_shoulder_Y") for s in ("right", "left")),
    ),
    "talos": RobotSpec(
        urdf="talos_data/robots/talos_reduced.urdf",
        root_link="base_link",
        gravity=_G_Z,
        hand_frames=("arm_right_7_link", "arm_left_7_link"),
        description="PAL Talos (reduced), 32 joints; no shoulder pitch at the hanging posture (axes 1 and 3 align)",
    ),
    "romeo": RobotSpec(
        urdf="romeo_description/urdf/romeo.urdf",
        root_link="base_link",
        gravity=_G_Z,
        hand_frames=("r_wrist", "l_wrist"),
        description="Aldebaran Romeo, 55 joints",
    ),
    "icub": RobotSpec(
        urdf="icub_description/robots/icub_reduced.urdf",
        root_link="base_link",
        gravity=_G_Z,
        hand_frames=("r_hand", "l_hand"),
        description="iCub (reduced), 29 joints",
    ),
    "g1": RobotSpec(
        urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf",
        root_link="pelvis",
        gravity=_G_Z,
        hand_frames=("right_wrist_roll_link", "left_wrist_roll_link"),
        description="Unitree G1, 29 joints, elbow at 90 degrees when q = 0",
    ),
    "simple_humanoid": RobotSpec(
        urdf="simple_humanoid_description/urdf/simple_humanoid.urdf",
        root_link="base_link",
        gravity=_G_Z,
        hand_frames=("r_wrist", "l_wrist"),
        description="simple humanoid (HRP-like), 29 joints",
    ),
    "cylinder_body": RobotSpec(
        urdf="generated:",
        root_link="trunk",
        gravity=_G_Y,
        hand_frames=("right_hand", "left_hand"),
        description="the paper's body: hinge joints, water-density cylinders (robots.body), 1.75 m, 75 kg",
    ),
}


def available_robots() -> tuple[str, ...]:
    """Names accepted by :func:`load_robot`."""
    return tuple(ROBOTS)


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data distribution.

    Raises
    ------
    RobotError
        When example-robot-data is not installed or the folder is missing.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotError("example-robot-data is not installed; `pip install example-robot-data`") from exc
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():
        raise RobotError(f"example-robot-data is installed but {path} does not exist (unexpected layout)")
    return path


def _ro(a) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, kw_only=True, eq=False)
class Robot:
    """A fixed-base robot model (immutable value; build scratch data with ``robot.model.createData()``).

    Attributes
    ----------
    name : str
        Registry name, or the URDF file stem for a path.
    urdf_path : Path
        The URDF the model was built from.
    model : pinocchio.Model
        Kinematic tree and inertias; ``model.gravity`` equals ``gravity``. Do not mutate.
    root_link : str
        The link welded to the world.
    gravity : ndarray, shape (3,)
        Gravity in the world frame [m/s^2].
    joint_names : tuple of str, length nv
        The URDF joint names in Pinocchio's q/v order.
    effort_limits : ndarray, shape (nv,)
        URDF ``<limit effort>`` per joint [N m] (``inf`` where none is given).
    lower_limits, upper_limits : ndarray, shape (nv,)
        URDF position limits [rad].
    hand_frames : tuple (right, left)
        Wrist frames, where known ("" otherwise).
    """

    name: str
    urdf_path: Path
    model: pin.Model = field(repr=False)
    root_link: str
    gravity: np.ndarray
    joint_names: tuple[str, ...]
    effort_limits: np.ndarray = field(repr=False)
    lower_limits: np.ndarray = field(repr=False)
    upper_limits: np.ndarray = field(repr=False)
    hand_frames: tuple[str, str] = ("", "")

    @property
    def nq(self) -> int:
        """Number of configuration coordinates (equals nv: revolute/prismatic joints only)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (one per joint)."""
        return int(self.model.nv)

    @property
    def mass_kg(self) -> float:
        """Total mass of all links [kg]."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name`` (a link, joint or fixed frame of the URDF).

        Raises
        ------
        RobotError
            Unknown name; the message lists the closest frame names.
        """
        if not isinstance(name, str) or not self.model.existFrame(name):
            names = [f.name for f in self.model.frames]
            close = difflib.get_close_matches(str(name), names, n=5, cutoff=0.4)
            hint = f"; closest: {', '.join(close)}" if close else f"; e.g. {', '.join(names[1:6])}"
            raise RobotError(f"robot {self.name!r} has no frame {name!r}{hint}")
        return int(self.model.getFrameId(name))

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in q and v (0-based, as in ``joint_names``).

        Raises
        ------
        RobotError
            Unknown joint; the message lists the closest joint names.
        """
        try:
            return self.joint_names.index(name)
        except ValueError:
            close = difflib.get_close_matches(str(name), self.joint_names, n=5, cutoff=0.4)
            hint = f"; closest: {', '.join(close)}" if close else ""
            raise RobotError(f"robot {self.name!r} has no joint {name!r}{hint}") from None

    def neutral(self) -> np.ndarray:
        """The zero configuration, shape (nq,) [rad]."""
        return pin.neutral(self.model)


def _urdf_root_link(path: Path) -> str:
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise RobotError(f"{path}: not a valid URDF (XML error: {exc})") from exc
    root = tree.getroot()
    if root.tag != "robot":
        raise RobotError(f"{path}: not a URDF (root element <{root.tag}>, expected <robot>)")
    links = [e.get("name") for e in root.findall("link")]
    children = {c.get("link") for c in root.findall("joint/child")}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise RobotError(f"{path}: expected exactly one root link, found {roots}")
    return roots[0]


def _regularise(model: pin.Model, chains) -> None:
    """Armature on the joints of each chain (:class:`RobotSpec`, ``regularised_chains``); modifies ``model``."""
    for chain in chains:
        distal = model.getJointId(chain[-1])
        armature = float(np.linalg.eigvalsh(model.inertias[distal].inertia)[0])
        for joint in chain:
            j = model.getJointId(joint)
            model.armature[model.joints[j].idx_v] = armature


def _build(path: Path, name: str, root_link: str | None, gravity, hand_frames=("", ""), chains=()) -> Robot:
    if not path.is_file():
        raise RobotError(f"URDF file not found: {path}")
    urdf_root = _urdf_root_link(path)
    if root_link is not None and root_link != urdf_root:
        raise RobotError(
            f"{path}: root_link {root_link!r} is not the URDF root link {urdf_root!r}; "
            "the robot is fixed at its URDF root (re-root the URDF to fix it elsewhere)"
        )
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise RobotError(f"{path}: Pinocchio cannot parse this URDF: {exc}") from exc
    if model.nv == 0:
        raise RobotError(f"{path}: the URDF has no movable joints")
    if model.nq != model.nv:
        raise RobotError(
            f"{path}: nq = {model.nq} != nv = {model.nv}; only revolute and prismatic joints are supported "
            "(continuous joints and free-flyers have no single angle)"
        )
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise RobotError(f"gravity must be a finite 3-vector [m/s^2], got {gravity!r}")
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    _regularise(model, chains)
    joint_names = tuple(model.names[1:])
    effort = np.array(model.effortLimit, dtype=float)
    effort[(effort <= 0) | (effort > 1e300)] = np.inf
    return Robot(
        name=name,
        urdf_path=path,
        model=model,
        root_link=urdf_root,
        gravity=_ro(g),
        joint_names=joint_names,
        effort_limits=_ro(effort),
        lower_limits=_ro(model.lowerPositionLimit),
        upper_limits=_ro(model.upperPositionLimit),
        hand_frames=tuple(hand_frames),
    )


def load_robot(name_or_urdf: str | Path = "human", *, root_link: str | None = None, gravity=None) -> Robot:
    """Load a named robot or a URDF file as a fixed-base :class:`Robot`.

    Parameters
    ----------
    name_or_urdf : str or Path
        A name from :func:`available_robots` (default ``'human'``) or a URDF path.
    root_link : str, optional
        For a path: the link fixed to the world; must be the URDF root link.
        For a name: must match the registry's root link if given.
    gravity : array-like, shape (3,), optional
        Gravity in the world frame [m/s^2]; default: the registry value
        for a name (-Y for ISB models, -Z otherwise), ``(0, 0, -9.81)`` (URDF/REP-103 convention) for a path.

    Returns
    -------
    Robot

    Raises
    ------
    RobotError
        Unknown name, missing or unparsable URDF, non-revolute joints, wrong root link, bad gravity.
    """
    if isinstance(name_or_urdf, str) and name_or_urdf in ROBOTS:
        spec = ROBOTS[name_or_urdf]
        if root_link is not None and root_link != spec.root_link:
            raise RobotError(f"robot {name_or_urdf!r} is fixed at {spec.root_link!r}, not {root_link!r}")
        if spec.urdf == "generated:":
            path = write_body_urdf()
        else:
            path = example_robot_data_dir() / spec.urdf
        return _build(path, name_or_urdf, spec.root_link, spec.gravity if gravity is None else gravity,
                      spec.hand_frames, spec.regularised_chains)
    path = Path(name_or_urdf)
    if isinstance(name_or_urdf, str) and path.suffix.lower() != ".urdf":
        close = difflib.get_close_matches(name_or_urdf, list(ROBOTS), n=3, cutoff=0.3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise RobotError(
            f"unknown robot {name_or_urdf!r}{hint}; known: {', '.join(ROBOTS)}; or pass a path to a .urdf file"
        )
    return _build(path, path.stem, root_link, _G_Z if gravity is None else gravity)


def load_body(*, height_m: float = 1.75, mass_kg: float = 75.0, density_kg_m3: float = WATER_DENSITY_KG_M3,
              path: str | Path | None = None):
    """Generate, write and load the cylinder body of :mod:`robots.body` (gravity -Y, root ``trunk``).

    Parameters
    ----------
    height_m, mass_kg, density_kg_m3 : float
        Body height [m], mass [kg] and density [kg/m^3], as in :func:`robots.body.body_links`.
    path : str or Path, optional
        Where to write the URDF (see :func:`robots.body.write_body_urdf`).

    Returns
    -------
    Robot
        The body, fixed at its trunk.

    Raises
    ------
    ValueError
        For a body size outside plausible human ranges (:func:`robots.body.check_body_size`).
    """
    check_body_size(height_m, mass_kg)
    spec = ROBOTS["cylinder_body"]
    urdf = write_body_urdf(path, height_m=height_m, mass_kg=mass_kg, density_kg_m3=density_kg_m3)
    return _build(urdf, "cylinder_body", spec.root_link, spec.gravity, spec.hand_frames)
