"""Joint maps: the recording's canonical DOFs onto a robot's URDF joints.

A recording (the paper's Sensuit, or any motion-capture pipeline) gives anatomical angles such as
``right_shoulder_flexion``; a robot has URDF joints such as ``right_shoulder_Z``. A :class:`JointMap` holds, per
canonical DOF, the URDF joint, a sign and a zero offset:

    q[joint] = offset_rad + sign * theta[dof]          theta[dof] = sign * (q[joint] - offset_rad)

The maps are data files, ``robots/data/joint_maps/<robot>.json``; how each sign was checked (forward kinematics
of a known posture) is written in ``robots/data/joint_maps/README.md`` and tested in tests/robots/test_robots.py.
Canonical angles are anatomical: positive shoulder flexion raises the hand anteriorly, positive abduction moves
it laterally, positive rotation is internal (with the elbow flexed the hand moves medially), positive elbow
flexion brings the wrist towards the shoulder; 0 is the anatomical posture (arm hanging, elbow straight).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robots.models import Robot, RobotError

__all__ = ["CANONICAL_DOFS", "JOINT_MAP_DIR", "JointMap", "UnmappedJointsError", "identity_joint_map",
           "joint_map_from_dict", "load_joint_map", "load_joint_map_for", "mapped_dofs", "shipped_map_files"]

CANONICAL_DOFS: tuple[str, ...] = tuple(
    f"{side}_{dof}"
    for side in ("right", "left")
    for dof in ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")
)
"""The recording DOFs every shipped map covers (the paper's 4 arm DOFs per side)."""

JOINT_MAP_DIR = Path(__file__).resolve().parent / "data" / "joint_maps"


def _ro(a, dtype=float) -> np.ndarray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, kw_only=True, eq=False)
class JointMap:
    """Canonical DOFs -> URDF joints of one robot (immutable; build with :func:`load_joint_map`).

    Attributes
    ----------
    robot_name : str
        The robot the map was validated against.
    dofs : tuple of str, length n
        Canonical DOF names, in the order of canonical angle vectors.
    joints : tuple of str, length n
        URDF joint names.
    sign : ndarray, shape (n,)
        +1 or -1.
    offset_rad : ndarray, shape (n,)
        URDF joint angle at canonical 0 [rad].
    index : ndarray of int, shape (n,)
        Indices of the joints in the robot's q and v.
    nq : int
        Size of the robot's q.
    """

    robot_name: str
    dofs: tuple[str, ...]
    joints: tuple[str, ...]
    sign: np.ndarray
    offset_rad: np.ndarray
    index: np.ndarray
    nq: int
    is_identity: bool = field(default=False, repr=False)

    def __len__(self) -> int:
        return len(self.dofs)

    def _check(self, name: str, a, size: int) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        if a.shape[-1:] != (size,):
            raise RobotError(f"{name} must have last dimension {size}, got shape {a.shape}")
        return a

    def to_q(self, theta, q_base=None) -> np.ndarray:
        """Canonical angles -> robot configuration.

        Parameters
        ----------
        theta : array-like, shape (..., n)
            Canonical angles [rad].
        q_base : array-like, shape (nq,) or (..., nq), optional
            Values of the joints outside the map
            (default zeros).

        Returns
        -------
        ndarray, shape (..., nq) — a new array [rad].
        """
        theta = self._check("theta", theta, len(self))
        base = np.zeros(self.nq) if q_base is None else self._check("q_base", q_base, self.nq)
        q = np.array(np.broadcast_to(base, theta.shape[:-1] + (self.nq,)), dtype=float)
        q[..., self.index] = self.offset_rad + self.sign * theta
        return q

    def from_q(self, q) -> np.ndarray:
        """Robot configuration -> canonical angles, shape (..., n) [rad] (``q``: shape (..., nq))."""
        q = self._check("q", q, self.nq)
        return self.sign * (q[..., self.index] - self.offset_rad)

    def rate_to_v(self, theta_rate, v_base=None) -> np.ndarray:
        """Canonical velocities or accelerations -> robot v-vector, shape (..., nq) (no offset; sign only)."""
        theta_rate = self._check("theta_rate", theta_rate, len(self))
        base = np.zeros(self.nq) if v_base is None else self._check("v_base", v_base, self.nq)
        v = np.array(np.broadcast_to(base, theta_rate.shape[:-1] + (self.nq,)), dtype=float)
        v[..., self.index] = self.sign * theta_rate
        return v

    def rate_from_v(self, v) -> np.ndarray:
        """Robot velocities (or torques) -> canonical, shape (..., n)."""
        v = self._check("v", v, self.nq)
        return self.sign * v[..., self.index]

    def select(self, dofs) -> "JointMap":
        """The sub-map of the named canonical DOFs, in the given order.

        Raises
        ------
        RobotError
            A DOF not in this map.
        """
        dofs = tuple(dofs)
        missing = [d for d in dofs if d not in self.dofs]
        if missing:
            raise RobotError(f"joint map for {self.robot_name!r} has no DOF(s) {missing}; it has {self.dofs}")
        k = [self.dofs.index(d) for d in dofs]
        return JointMap(robot_name=self.robot_name, dofs=dofs, joints=tuple(self.joints[i] for i in k),
                        sign=_ro(self.sign[k]), offset_rad=_ro(self.offset_rad[k]),
                        index=_ro(self.index[k], int), nq=self.nq,
                        is_identity=bool(np.all(self.sign[k] == 1) and np.all(self.offset_rad[k] == 0)))


def joint_map_from_dict(robot: Robot, mapping: dict, *, dofs=None) -> JointMap:
    """Build and validate a map from ``{dof: {"joint": str, "sign": +1|-1, "offset_rad": float}}``.

    Parameters
    ----------
    robot : Robot
        Every joint named must exist in it.
    mapping : dict
        Canonical DOF -> entry, as in the JSON files' ``"dofs"`` object.
    dofs : iterable of str, optional
        Keep only these DOFs, in this order (default: all, file order).

    Raises
    ------
    RobotError
        Unknown URDF joint (with the closest names), a sign other than +-1, a non-finite offset, a joint
        used twice.
    """
    if not isinstance(mapping, dict) or not mapping:
        raise RobotError(f"a joint map must be a non-empty dict of DOF -> entry, got {type(mapping).__name__}")
    names, joints, signs, offsets, index = [], [], [], [], []
    for dof, entry in mapping.items():
        if not isinstance(entry, dict) or "joint" not in entry:
            raise RobotError(f"joint map entry {dof!r} must be a dict with a 'joint' key, got {entry!r}")
        joint = entry["joint"]
        sign = entry.get("sign", 1)
        offset = float(entry.get("offset_rad", 0.0))
        if sign not in (1, -1):
            raise RobotError(f"joint map entry {dof!r}: sign must be +1 or -1, got {sign!r}")
        if not np.isfinite(offset):
            raise RobotError(f"joint map entry {dof!r}: offset_rad must be finite, got {offset!r}")
        try:
            index.append(robot.joint_index(joint))
        except RobotError as exc:
            raise RobotError(f"joint map entry {dof!r}: {exc}") from None
        names.append(dof)
        joints.append(joint)
        signs.append(float(sign))
        offsets.append(offset)
    dup = {j for j in joints if joints.count(j) > 1}
    if dup:
        raise RobotError(f"joint map for {robot.name!r} uses joint(s) {sorted(dup)} for more than one DOF")
    full = JointMap(robot_name=robot.name, dofs=tuple(names), joints=tuple(joints), sign=_ro(signs),
                    offset_rad=_ro(offsets), index=_ro(index, int), nq=robot.nq)
    return full.select(names if dofs is None else dofs)


def load_joint_map(robot: Robot, *, dofs=None, path: str | Path | None = None) -> JointMap:
    """Load ``robots/data/joint_maps/<robot.name>.json`` (or ``path``) and validate it against ``robot``.

    Parameters
    ----------
    robot : Robot
    dofs : iterable of str, optional
        Keep only these canonical DOFs, in this order (e.g. the 4 right-arm DOFs).
    path : str or Path, optional
        Another map file with the same format.

    Raises
    ------
    RobotError
        No map for this robot, malformed file, or an invalid entry (see :func:`joint_map_from_dict`).
    """
    path = JOINT_MAP_DIR / f"{robot.name}.json" if path is None else Path(path)
    if not path.is_file():
        shipped = sorted(p.stem for p in JOINT_MAP_DIR.glob("*.json"))
        raise RobotError(f"no joint map {path} for robot {robot.name!r}; shipped maps: {shipped}; "
                         "pass path= or build one with joint_map_from_dict")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise RobotError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict) or "dofs" not in data:
        raise RobotError(f"{path}: expected an object with a 'dofs' key")
    try:
        return joint_map_from_dict(robot, data["dofs"], dofs=dofs)
    except RobotError as exc:
        raise RobotError(f"{path}: {exc}") from None


def identity_joint_map(robot: Robot, *, joints=None) -> JointMap:
    """Drive URDF joints directly (DOF name = joint name, sign +1, offset 0); default: every joint of the robot."""
    joints = robot.joint_names if joints is None else tuple(joints)
    return joint_map_from_dict(robot, {j: {"joint": j} for j in joints})


class UnmappedJointsError(RobotError):
    """Recorded DOFs that no shipped joint map of the robot drives; the message lists them by name."""


def shipped_map_files(robot: Robot) -> tuple[Path, ...]:
    """The shipped maps of ``robot``: ``<name>.json`` (the canonical arm DOFs) then ``<name>/*.json`` (the columns
    of one dataset each, e.g. ``human/ui_prmd_vicon.json``)."""
    main = JOINT_MAP_DIR / f"{robot.name}.json"
    extra = sorted((JOINT_MAP_DIR / robot.name).glob("*.json"))
    return tuple(([main] if main.is_file() else []) + extra)


def _shipped_entries(robot: Robot) -> dict:
    """DOF -> (entry, file) over every shipped map of ``robot`` (the first file naming a DOF wins)."""
    entries: dict = {}
    for path in shipped_map_files(robot):
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise RobotError(f"{path}: not valid JSON ({exc})") from exc
        for dof, entry in data.get("dofs", {}).items():
            entries.setdefault(dof, (entry, path))
    return entries


def mapped_dofs(robot: Robot, dofs) -> tuple[str, ...]:
    """The names in ``dofs`` (recorded DOFs or columns) that a shipped map of ``robot`` drives, in their order."""
    entries = _shipped_entries(robot)
    return tuple(d for d in dofs if d in entries)


def load_joint_map_for(robot: Robot, dofs) -> JointMap:
    """The joint map that drives exactly ``dofs``, from every shipped map of ``robot`` (:func:`shipped_map_files`).

    A recording's DOFs may come from several maps (the canonical arm DOFs of ``<robot>.json`` and the columns of
    a dataset map); each DOF is taken from the first map that names it.

    Parameters
    ----------
    robot : Robot
        The robot to drive.
    dofs : iterable of str
        The recorded DOFs (e.g. a model's ``joint_names``), in the order of its angle vectors.

    Returns
    -------
    JointMap
        With ``dofs`` in that order.

    Raises
    ------
    UnmappedJointsError
        Some DOFs have no map on this robot: all of them are named, with the shipped map files.
    RobotError
        Two of the DOFs drive the same URDF joint (e.g. ``right_shoulder_flexion`` and ``right_shoulder.Y``), or a
        malformed map file.
    """
    dofs = tuple(dofs)
    entries = _shipped_entries(robot)
    missing = [d for d in dofs if d not in entries]
    if missing:
        files = [p.name for p in shipped_map_files(robot)] or ["(none)"]
        raise UnmappedJointsError(
            f"{len(missing)} of the {len(dofs)} recorded joints have no map on robot {robot.name!r}: "
            f"{', '.join(missing)}; the maps of {robot.name!r} ({', '.join(files)}) drive {len(entries)} others. "
            "Fit the model with only mapped joints (tfs fit --joints all keeps those), choose another --robot, or "
            "add the joints to a map")
    return joint_map_from_dict(robot, {d: entries[d][0] for d in dofs})
