"""A robot's visual geometry for the 3D view: the URDF's meshes and primitives, each mesh file held once.

Pinocchio's visual model (``pinocchio.buildGeomFromUrdf(..., pinocchio.VISUAL)``) gives every visual element of
the URDF with its parent joint and its placement in that joint's frame. A mesh element keeps its file's bytes
in a library shared by every element (and every scene) that uses the file, with its per-element scale in the
element's intrinsic transform; a URDF cylinder (the cylinder body of :mod:`robots.body`), box or sphere becomes a
three.js primitive.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.models import Robot, RobotError

__all__ = ["NoVisualsError", "RobotVisuals", "Visual", "robot_visuals"]

STL_RECORD_BYTES = 50
"""Bytes per triangle of a binary STL file (normal, three vertices as float32, a 2-byte attribute)."""
STL_HEADER_BYTES = 84
"""Bytes before the first triangle of a binary STL file (80-byte header and the uint32 triangle count)."""


class NoVisualsError(RobotError):
    """The robot's URDF has no visual geometry the 3D view can draw (or its mesh files cannot be read)."""


@dataclass(frozen=True, kw_only=True, eq=False)
class Visual:
    """One visual element of a robot.

    Attributes
    ----------
    name : str
        Pinocchio's geometry name (the link name and an index).
    joint : int
        Index of the parent joint in the Pinocchio model (0: the world, i.e. the fixed root).
    matrix : ndarray, shape (4, 4)
        Intrinsic transform of the drawn three.js object in the joint frame: the URDF placement, times the mesh
        scale (meshes) or the turn of three.js's Y-axis cylinder onto the URDF's Z-axis one (cylinders).
    kind : str
        ``'mesh'``, ``'cylinder'``, ``'box'`` or ``'sphere'``.
    mesh : str
        Key of the mesh in :attr:`RobotVisuals.meshes` ('' for a primitive).
    size : tuple of float
        Primitive dimensions [m]: cylinder (radius, length), box (x, y, z), sphere (radius,); () for a mesh.
    lowest_m : float
        Lowest point of the element along the robot's up axis (against gravity) in the zero posture [m] (used
        to stand the robot on the floor).
    """

    name: str
    joint: int
    matrix: np.ndarray
    kind: str
    mesh: str = ""
    size: tuple = ()
    lowest_m: float = 0.0


@dataclass(frozen=True, kw_only=True, eq=False)
class RobotVisuals:
    """Every visual element of a robot and the mesh files they use, each file once.

    Attributes
    ----------
    robot : Robot
        The robot.
    visuals : tuple of Visual
        Its visual elements.
    meshes : dict of str to bytes
        Mesh key (``stl-`` and a digest of the content) -> the binary STL file.
    """

    robot: Robot
    visuals: tuple[Visual, ...]
    meshes: dict

    @property
    def joints(self) -> tuple[int, ...]:
        """The parent joints of the visuals, sorted (the scene nodes that carry them)."""
        return tuple(sorted({v.joint for v in self.visuals}))

    @property
    def floor_m(self) -> float:
        """Lowest point of the robot along its up axis in the zero posture [m]."""
        return min(v.lowest_m for v in self.visuals)


def _stl_vertices(data: bytes, path: str) -> np.ndarray:
    """Vertices of a binary STL file, shape (3 n, 3) (its size must match its triangle count)."""
    if len(data) < STL_HEADER_BYTES:
        raise NoVisualsError(f"mesh {path}: {len(data)} bytes, too short for a binary STL file")
    n = int(np.frombuffer(data[80:84], dtype="<u4")[0])
    if len(data) != STL_HEADER_BYTES + STL_RECORD_BYTES * n or n == 0:
        raise NoVisualsError(f"mesh {path}: not a binary STL file ({len(data)} bytes for {n} triangles); the 3D "
                             "view reads binary STL meshes only")
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                        count=n, offset=STL_HEADER_BYTES)
    return rec["v"].reshape(-1, 3).astype(float)


def _rot_x_quarter() -> np.ndarray:
    """The homogeneous turn of +90 deg about X (three.js cylinders lie along Y, URDF cylinders along Z)."""
    m = np.eye(4)
    m[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
    return m


def robot_visuals(robot: Robot) -> RobotVisuals:
    """The visual geometry of ``robot`` from its URDF (meshes found through example-robot-data's package folder
    or relative to the URDF).

    Parameters
    ----------
    robot : Robot
        The robot (:func:`robots.models.load_robot`).

    Returns
    -------
    RobotVisuals
        Its visual elements and mesh library.

    Raises
    ------
    NoVisualsError
        When the URDF has no visual element, a mesh file cannot be read or is not a binary STL, or a geometry
        type cannot be drawn.
    """
    from robots.models import example_robot_data_dir

    package_dirs = [str(Path(robot.urdf_path).parent)]
    try:
        package_dirs.insert(0, str(example_robot_data_dir().parent.parent))
    except RobotError:
        pass
    try:
        geom = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.VISUAL, package_dirs=package_dirs)
    except (RuntimeError, ValueError) as exc:
        raise NoVisualsError(f"robot {robot.name!r}: the visual geometry of {robot.urdf_path} cannot be loaded "
                             f"({exc}); the 3D view needs the URDF's meshes") from exc
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.neutral())
    up = -np.asarray(robot.gravity, dtype=float) / np.linalg.norm(robot.gravity)
    meshes: dict[str, bytes] = {}
    by_path: dict[str, tuple[str, np.ndarray]] = {}
    visuals = []
    for g in geom.geometryObjects:
        placement = np.asarray(g.placement.homogeneous, dtype=float)
        kind_name = type(g.geometry).__name__
        mesh_path = str(g.meshPath)
        if kind_name.startswith("BVHModel") or mesh_path.lower().endswith(".stl"):
            if mesh_path not in by_path:
                try:
                    raw = Path(mesh_path).read_bytes()
                except OSError as exc:
                    raise NoVisualsError(f"robot {robot.name!r}: mesh {mesh_path} cannot be read ({exc.strerror})"
                                         ) from None
                key = "stl-" + hashlib.sha256(raw).hexdigest()[:16]
                meshes[key] = raw
                by_path[mesh_path] = (key, _stl_vertices(raw, mesh_path))
            key, verts = by_path[mesh_path]
            matrix = placement @ np.diag(np.append(np.asarray(g.meshScale, dtype=float), 1.0))
            visual = Visual(name=g.name, joint=int(g.parentJoint), matrix=matrix, kind="mesh", mesh=key,
                            lowest_m=_lowest(data, up, g.parentJoint, matrix, verts))
        elif kind_name == "Cylinder":
            r, length = float(g.geometry.radius), 2.0 * float(g.geometry.halfLength)
            ends = np.array([[0, 0, -length / 2], [0, 0, length / 2]])
            visual = Visual(name=g.name, joint=int(g.parentJoint), matrix=placement @ _rot_x_quarter(),
                            kind="cylinder", size=(r, length),
                            lowest_m=_lowest(data, up, g.parentJoint, placement, ends) - r)
        elif kind_name == "Box":
            half = np.asarray(g.geometry.halfSide, dtype=float)
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
            visual = Visual(name=g.name, joint=int(g.parentJoint), matrix=placement, kind="box",
                            size=tuple(2 * half), lowest_m=_lowest(data, up, g.parentJoint, placement, corners))
        elif kind_name == "Sphere":
            r = float(g.geometry.radius)
            visual = Visual(name=g.name, joint=int(g.parentJoint), matrix=placement, kind="sphere", size=(r,),
                            lowest_m=_lowest(data, up, g.parentJoint, placement, np.zeros((1, 3))) - r)
        else:
            raise NoVisualsError(f"robot {robot.name!r}: visual {g.name} has a geometry the 3D view cannot draw "
                                 f"({kind_name}; it draws STL meshes, cylinders, boxes and spheres)")
        visuals.append(visual)
    if not visuals:
        raise NoVisualsError(f"robot {robot.name!r}: its URDF {robot.urdf_path} has no <visual> element (no meshes, "
                             "no primitives); the 3D view has nothing to draw")
    return RobotVisuals(robot=robot, visuals=tuple(visuals), meshes=meshes)


def _lowest(data, up: np.ndarray, joint: int, matrix: np.ndarray, points: np.ndarray) -> float:
    """Lowest height along ``up`` of ``points`` (element coordinates), the joint at its zero-posture pose."""
    world = np.asarray(data.oMi[joint].homogeneous) @ matrix
    return float(np.min((points @ world[:3, :3].T + world[:3, 3]) @ up))
