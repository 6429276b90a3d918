"""The paper's own body (§3.2): a humanoid of hinge joints whose links are cylinders of water density.

Ijspeert, Nakanishi & Schaal (2001) replay the movements on "a 41 DOF humanoid ... links as cylinders of water
density, dimensions matched to the patient, body fixed at the hip". The paper gives no table, so the dimensions
here come from a stated anthropometric source:

* segment lengths as fractions of body height H: Winter, *Biomechanics and Motor Control of Human Movement*
  (4th ed., 2009), Fig. 4.1 (after Drillis & Contini 1966): upper arm 0.186 H, forearm 0.146 H, hand 0.108 H,
  shoulder width 0.259 H, hip width 0.191 H, thigh 0.245 H (hip 0.530 H to knee 0.285 H), shank 0.246 H (knee to
  ankle 0.039 H), foot length 0.152 H, trunk 0.288 H (hip 0.530 H to shoulder 0.818 H), head and neck 0.182 H
  (shoulder 0.818 H to vertex 1.000 H);
* segment masses as fractions of body mass M: Winter (2009) Table 4.1 (after Dempster 1955): hand 0.006,
  forearm 0.016, upper arm 0.028, thigh 0.100, leg (shank) 0.0465, foot 0.0145, head and neck 0.081,
  trunk 0.497 (the fractions add up to 1.000).

Each segment is a solid cylinder of length h (the segment length) and density rho = 1000 kg/m^3; its radius is
chosen so that the cylinder has the segment's mass: r = sqrt(m / (rho * pi * h)). About its centre, with z along
the cylinder axis, Ixx = Iyy = m (3 r^2 + h^2) / 12 and Izz = m r^2 / 2 (these are the values written in the
URDF, with the inertial frame rotated so that its z is the segment axis).

Kinematics follow the ISB convention of human.urdf: Y up, X anterior, Z to the right, gravity -Y; in the zero
posture the arms hang along -Y, palms facing the thighs, feet point along +X. The trunk is the root link (fixed
to the world at the hip-joint height, origin midway between the hips). Hinges (29): neck 3; per arm shoulder 3
(flexion, abduction, internal rotation), elbow 2 (flexion, pronation), wrist 2 (flexion, abduction); per leg
hip 3, knee 1, ankle 2. Axes are mirrored left/right so that the canonical angle of a joint has the same meaning on
both sides (positive shoulder flexion raises the hand anteriorly, positive abduction moves it laterally, positive
elbow flexion brings the wrist towards the shoulder, positive rotation is internal). The paper's 41 DOFs include
the torso and the fingers, which the source does not describe; they are left out here.

Effort limits are generous placeholders (not measured strength): the paper monitors torques rather than reporting
limits.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tfs.files import atomic_write

__all__ = [
    "WATER_DENSITY_KG_M3",
    "HEIGHT_RANGE_M",
    "MASS_RANGE_KG",
    "BMI_RANGE_KG_M2",
    "CylinderLink",
    "body_links",
    "body_urdf",
    "check_body_size",
    "parse_body",
    "write_body_urdf",
]

HEIGHT_RANGE_M = (0.5, 2.5)
"""Body heights the anthropometric ratios are used for [m] (a young child to the tallest adults)."""

MASS_RANGE_KG = (10.0, 300.0)
"""Body masses the ratios are used for [kg]."""

BMI_RANGE_KG_M2 = (10.0, 80.0)
"""Mass / height^2 a human body has [kg/m^2] (far below the underweight and above the extreme obesity seen)."""

WATER_DENSITY_KG_M3 = 1000.0

# Winter (2009) Fig. 4.1 / Table 4.1: (length / H, mass / M).
_SEGMENTS = {
    "trunk": (0.288, 0.497),
    "head": (0.182, 0.081),
    "upper_arm": (0.186, 0.028),
    "forearm": (0.146, 0.016),
    "hand": (0.108, 0.006),
    "thigh": (0.245, 0.100),
    "shank": (0.246, 0.0465),
    "foot": (0.152, 0.0145),
}
_SHOULDER_WIDTH = 0.259  # / H
_HIP_WIDTH = 0.191  # / H
_ANKLE_HEIGHT = 0.039  # / H
_HEEL_FRACTION = 0.25  # part of the foot behind the ankle (assumption, not in the source)

_EFFORT_NM = {"neck": 50.0, "shoulder": 120.0, "elbow": 80.0, "wrist": 30.0, "hip": 250.0, "knee": 250.0,
              "ankle": 150.0}
_VELOCITY_RAD_S = 15.0


@dataclass(frozen=True, kw_only=True)
class CylinderLink:
    """One body segment as a solid cylinder.

    Attributes
    ----------
    name : str
        URDF link name.
    mass_kg : float
        Segment mass [kg].
    length_m : float
        Cylinder length h [m].
    radius_m : float
        Cylinder radius r [m], from m = rho * pi * r^2 * h.
    centre_m : tuple of 3 floats
        Cylinder centre in the link frame [m].
    axis : str
        'y' (vertical segment) or 'x' (foot): link-frame direction of the cylinder axis.
    """

    name: str
    mass_kg: float
    length_m: float
    radius_m: float
    centre_m: tuple[float, float, float]
    axis: str

    @property
    def inertia_axial(self) -> float:
        """Izz = m r^2 / 2 about the cylinder axis through the centre [kg m^2]."""
        return 0.5 * self.mass_kg * self.radius_m**2

    @property
    def inertia_transverse(self) -> float:
        """Ixx = Iyy = m (3 r^2 + h^2) / 12 about transverse axes through the centre [kg m^2]."""
        return self.mass_kg * (3.0 * self.radius_m**2 + self.length_m**2) / 12.0

    def inertia_link_frame(self) -> np.ndarray:
        """Rotational inertia about the centre in link-frame axes, shape (3, 3) [kg m^2]."""
        diag = np.full(3, self.inertia_transverse)
        diag["xyz".index(self.axis)] = self.inertia_axial
        return np.diag(diag)


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def check_body_size(height_m: float, mass_kg: float) -> tuple[float, float]:
    """Refuse a body size outside plausible human ranges (:data:`HEIGHT_RANGE_M`, :data:`MASS_RANGE_KG`,
    :data:`BMI_RANGE_KG_M2`): Winter's ratios describe humans, and a 10 m or 1 kg "patient" is a typo.

    Parameters
    ----------
    height_m : float
        Body height [m].
    mass_kg : float
        Body mass [kg].

    Returns
    -------
    tuple of float
        ``(height_m, mass_kg)`` as floats.

    Raises
    ------
    ValueError
        Naming the value, the plausible range and what to do.
    """
    H = _check_positive("height_m", height_m)
    M = _check_positive("mass_kg", mass_kg)
    lo, hi = HEIGHT_RANGE_M
    if not lo <= H <= hi:
        hint = " (a height in centimetres? give metres)" if 50 <= H <= 250 else ""
        raise ValueError(f"body height {H:g} m is outside the plausible human range {lo:g}-{hi:g} m{hint}")
    lo, hi = MASS_RANGE_KG
    if not lo <= M <= hi:
        raise ValueError(f"body mass {M:g} kg is outside the plausible human range {lo:g}-{hi:g} kg")
    bmi = M / H**2
    lo, hi = BMI_RANGE_KG_M2
    if not lo <= bmi <= hi:
        raise ValueError(f"body mass {M:g} kg at height {H:g} m gives {bmi:.1f} kg/m^2, outside the plausible human "
                         f"range {lo:g}-{hi:g} kg/m^2: check the height and the mass")
    return H, M


def parse_body(text: str) -> tuple[float, float]:
    """A body size from ``height=METRES,mass=KG`` (e.g. ``height=1.75,mass=70``), checked by
    :func:`check_body_size`.

    Parameters
    ----------
    text : str
        The two values, in either order, comma-separated.

    Returns
    -------
    tuple of float
        ``(height_m, mass_kg)``.

    Raises
    ------
    ValueError
        When the text does not have that form or a value is implausible.
    """
    values = {}
    for part in str(text).split(","):
        key, sep, value = part.partition("=")
        key = key.strip().lower()
        if not sep or key not in ("height", "mass") or key in values:
            raise ValueError(f"body {text!r}: expected height=METRES,mass=KG, e.g. height=1.75,mass=70")
        try:
            values[key] = float(value)
        except ValueError:
            raise ValueError(f"body {text!r}: {key} must be a number, got {value.strip()!r}") from None
    if set(values) != {"height", "mass"}:
        raise ValueError(f"body {text!r}: give both, height=METRES,mass=KG, e.g. height=1.75,mass=70")
    return check_body_size(values["height"], values["mass"])


def body_links(*, height_m: float = 1.75, mass_kg: float = 75.0,
               density_kg_m3: float = WATER_DENSITY_KG_M3) -> tuple[CylinderLink, ...]:
    """The massive links of the body, scaled to a person (Winter 2009 ratios, see the module docstring).

    Parameters
    ----------
    height_m : float
        Body height H [m].
    mass_kg : float
        Body mass M [kg].
    density_kg_m3 : float
        Cylinder density [kg/m^3]; water (1000) as in the paper.

    Returns
    -------
    tuple of CylinderLink — trunk, head, then per side (right, left) upper_arm, forearm, hand, thigh, shank, foot.
    """
    H = _check_positive("height_m", height_m)
    M = _check_positive("mass_kg", mass_kg)
    rho = _check_positive("density_kg_m3", density_kg_m3)

    def cyl(name, seg, centre, axis="y"):
        frac_len, frac_mass = _SEGMENTS[seg]
        h, m = frac_len * H, frac_mass * M
        return CylinderLink(name=name, mass_kg=m, length_m=h, radius_m=math.sqrt(m / (rho * math.pi * h)),
                            centre_m=centre, axis=axis)

    links = [cyl("trunk", "trunk", (0.0, 0.5 * _SEGMENTS["trunk"][0] * H, 0.0)),
             cyl("head", "head", (0.0, 0.5 * _SEGMENTS["head"][0] * H, 0.0))]
    for side in ("right", "left"):
        for seg in ("upper_arm", "forearm", "hand", "thigh", "shank"):
            links.append(cyl(f"{side}_{seg}", seg, (0.0, -0.5 * _SEGMENTS[seg][0] * H, 0.0)))
        foot_len = _SEGMENTS["foot"][0] * H
        links.append(cyl(f"{side}_foot", "foot", ((0.5 - _HEEL_FRACTION) * foot_len, -0.5 * _ANKLE_HEIGHT * H, 0.0),
                         axis="x"))
    return tuple(links)


def _fmt(*xs: float) -> str:
    return " ".join(f"{x:.17g}" for x in xs)


def body_urdf(*, height_m: float = 1.75, mass_kg: float = 75.0,
              density_kg_m3: float = WATER_DENSITY_KG_M3) -> str:
    """URDF text of the cylinder body (see the module docstring for geometry and sources).

    Parameters
    ----------
    height_m, mass_kg, density_kg_m3 : float
        As in :func:`body_links`.

    Returns
    -------
    str — a URDF with root link ``trunk``, 29 revolute joints, visual cylinders, no collision geometry.
    """
    H = _check_positive("height_m", height_m)
    links = {c.name: c for c in body_links(height_m=height_m, mass_kg=mass_kg, density_kg_m3=density_kg_m3)}
    out = ['<?xml version="1.0"?>',
           f'<!-- generated by robots.body: H = {H:g} m, M = {mass_kg:g} kg, rho = {density_kg_m3:g} kg/m^3;',
           '     segment ratios from Winter (2009) Fig. 4.1 and Table 4.1; ISB axes, Y up -->',
           f'<robot name="cylinder_body_{H:g}m_{mass_kg:g}kg">']

    def link(name):
        c = links.get(name)
        if c is None:
            out.append(f'  <link name="{name}"/>')
            return
        rpy = (-math.pi / 2, 0.0, 0.0) if c.axis == "y" else (0.0, math.pi / 2, 0.0)  # local z -> segment axis
        it, ia = c.inertia_transverse, c.inertia_axial
        out.extend([
            f'  <link name="{name}">',
            '    <inertial>',
            f'      <origin xyz="{_fmt(*c.centre_m)}" rpy="{_fmt(*rpy)}"/>',
            f'      <mass value="{c.mass_kg:.17g}"/>',
            f'      <inertia ixx="{it:.17g}" ixy="0" ixz="0" iyy="{it:.17g}" iyz="0" izz="{ia:.17g}"/>',
            '    </inertial>',
            '    <visual>',
            f'      <origin xyz="{_fmt(*c.centre_m)}" rpy="{_fmt(*rpy)}"/>',
            f'      <geometry><cylinder radius="{c.radius_m:.17g}" length="{c.length_m:.17g}"/></geometry>',
            '    </visual>',
            '  </link>'])

    def joint(name, parent, child, xyz, axis, lower, upper, group):
        out.extend([
            f'  <joint name="{name}" type="revolute">',
            f'    <origin xyz="{_fmt(*xyz)}" rpy="0 0 0"/>',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <axis xyz="{_fmt(*axis)}"/>',
            f'    <limit lower="{lower:.17g}" upper="{upper:.17g}" effort="{_EFFORT_NM[group]:g}" '
            f'velocity="{_VELOCITY_RAD_S:g}"/>',
            '  </joint>'])

    def chain(parent, child, xyz, dofs, group):
        """dofs: list of (joint name, axis, lower, upper); virtual links between hinges of one joint."""
        for k, (jname, axis, lo, hi) in enumerate(dofs):
            last = k == len(dofs) - 1
            cname = child if last else f"{child}_virtual_{k + 1}"
            joint(jname, parent, cname, xyz if k == 0 else (0.0, 0.0, 0.0), axis, lo, hi, group)
            link(cname)
            parent = cname

    pi = math.pi
    link("trunk")
    trunk_h = _SEGMENTS["trunk"][0] * H
    chain("trunk", "head", (0.0, trunk_h, 0.0),
          [("neck_flexion", (0, 0, -1), -1.2, 1.2), ("neck_lateral_flexion", (1, 0, 0), -1.0, 1.0),
           ("neck_rotation", (0, 1, 0), -1.4, 1.4)], "neck")
    for side, s in (("right", 1.0), ("left", -1.0)):
        # s = +1 right (+Z), -1 left: mirrored axes give both sides the same canonical meaning.
        chain("trunk", f"{side}_upper_arm", (0.0, trunk_h, s * 0.5 * _SHOULDER_WIDTH * H),
              [(f"{side}_shoulder_flexion", (0, 0, 1), -pi / 2, pi),
               (f"{side}_shoulder_abduction", (-s, 0, 0), -pi / 3, pi),
               (f"{side}_shoulder_rotation", (0, s, 0), -pi / 2, pi / 2)], "shoulder")
        chain(f"{side}_upper_arm", f"{side}_forearm", (0.0, -_SEGMENTS["upper_arm"][0] * H, 0.0),
              [(f"{side}_elbow_flexion", (0, 0, 1), 0.0, 2.6),
               (f"{side}_elbow_pronation", (0, s, 0), -pi / 2, pi / 2)], "elbow")
        chain(f"{side}_forearm", f"{side}_hand", (0.0, -_SEGMENTS["forearm"][0] * H, 0.0),
              [(f"{side}_wrist_flexion", (0, 0, 1), -1.2, 1.2),
               (f"{side}_wrist_abduction", (-s, 0, 0), -0.5, 0.5)], "wrist")
        chain("trunk", f"{side}_thigh", (0.0, 0.0, s * 0.5 * _HIP_WIDTH * H),
              [(f"{side}_hip_flexion", (0, 0, 1), -0.5, 2.0),
               (f"{side}_hip_abduction", (-s, 0, 0), -0.5, 0.8),
               (f"{side}_hip_rotation", (0, s, 0), -0.8, 0.8)], "hip")
        chain(f"{side}_thigh", f"{side}_shank", (0.0, -_SEGMENTS["thigh"][0] * H, 0.0),
              [(f"{side}_knee_flexion", (0, 0, -1), 0.0, 2.4)], "knee")
        chain(f"{side}_shank", f"{side}_foot", (0.0, -_SEGMENTS["shank"][0] * H, 0.0),
              [(f"{side}_ankle_dorsiflexion", (0, 0, 1), -0.8, 0.5),
               (f"{side}_ankle_eversion", (-s, 0, 0), -0.5, 0.5)], "ankle")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def write_body_urdf(path: str | Path | None = None, *, height_m: float = 1.75, mass_kg: float = 75.0,
                    density_kg_m3: float = WATER_DENSITY_KG_M3) -> Path:
    """Write :func:`body_urdf` to ``path`` (default: a file named by the parameters in the temp folder).

    Parameters
    ----------
    path : str or Path, optional
        Output file; parent folders are created.
    height_m, mass_kg, density_kg_m3 : float
        As in :func:`body_links`.

    Returns
    -------
    Path — the written file (rewritten atomically, so concurrent writers of the same body are safe).
    """
    text = body_urdf(height_m=height_m, mass_kg=mass_kg, density_kg_m3=density_kg_m3)
    if path is None:
        path = Path(tempfile.gettempdir()) / "tfs_robots" / (
            f"cylinder_body_{height_m:g}m_{mass_kg:g}kg_{density_kg_m3:g}.urdf")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_file() and path.read_text() == text:
        return path
    return atomic_write(path, text)
