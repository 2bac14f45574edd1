#!/usr/bin/env python3
"""Generate the packaged robot descriptions of ``robot_model`` from standard-DH tables.

Writes, for each robot, ``<name>.urdf`` and its sidecar ``<name>.yaml`` into
``robot_model/urdf/`` (or ``--out-dir``). The output is deterministic: running the script
twice gives byte-identical files, and ``--check`` exits with status 1 when the files in the
tree differ from what the tables below produce (use it in CI after editing a table).

Convention (standard DH, Craig's "distal" form as in Corke's Robotics Toolbox):
``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; link *i*'s body frame is DH frame *i*, at the
*end* of ``T_i``, and the link's centre of mass ``r_i`` and inertia ``I_i`` (about the centre of
mass) are expressed in it. URDF puts a joint's child frame right after the joint rotation, i.e.
*before* ``Tz(d_i) Tx(a_i) Rx(alpha_i)``, so that fixed transform goes

- into the inertial origin of link *i* (xyz = ``(a_i, 0, d_i) + Rx(alpha_i) r_i``,
  rpy = ``(alpha_i, 0, 0)``, inertia tensor unchanged since it is expressed in DH frame *i*), and
- into the origin of joint *i+1* (xyz = ``(a_i, 0, d_i)``, rpy = ``(alpha_i, 0, 0)``) or of the
  fixed tool joint after the last link.

Usage::

    python scripts/gen_urdf.py            # (re)write robot_model/urdf/*.urdf|yaml
    python scripts/gen_urdf.py --check    # verify the files in the tree are current
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

DEFAULT_OUT_DIR = Path(__file__).resolve().parent.parent / "robot_model" / "urdf"

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


@dataclass(frozen=True)
class DHLink:
    """One standard-DH link with its dynamics and the limits of the joint that drives it.

    Attributes:
        a: Link length a_i [m].
        alpha: Link twist alpha_i [rad].
        d: Link offset d_i [m].
        mass: Link mass [kg].
        com: Centre of mass r_i in DH frame i [m].
        inertia: Inertia tensor about the centre of mass, axes of DH frame i [kg m^2].
        lower: Lower joint position limit [rad].
        upper: Upper joint position limit [rad].
        velocity: Symmetric joint velocity bound [rad/s].
        effort: Symmetric joint torque bound [Nm].
        rotor_inertia: Motor rotor inertia Jm, motor side [kg m^2].
        gear_ratio: Gear ratio G (motor turns per joint turn; sign is irrelevant here).
    """

    a: float
    alpha: float
    d: float
    mass: float
    com: Vec3
    inertia: Mat3
    lower: float
    upper: float
    velocity: float
    effort: float
    rotor_inertia: float = 0.0
    gear_ratio: float = 0.0

    @property
    def armature(self) -> float:
        """Rotor inertia reflected to the joint, ``G^2 Jm`` [kg m^2]."""
        return self.gear_ratio**2 * self.rotor_inertia


@dataclass(frozen=True)
class RobotSpec:
    """A serial robot: DH links, a fixed tip frame and the sidecar metadata.

    Attributes:
        name: File stem and URDF robot name.
        description: One paragraph for the sidecar, saying where the numbers come from.
        links: The DH links, base to tip.
        tip_frame: Name of the fixed frame after the last link.
        tip_offset: Position of the tip frame in the last DH frame [m].
        task: Default task type of the loader (``"position"`` or ``"xy"``).
        gravity: Gravity acceleration in the world frame [m/s^2].
        comment: Extra lines written as an XML comment at the top of the URDF.
    """

    name: str
    description: str
    links: tuple[DHLink, ...]
    tip_frame: str
    tip_offset: Vec3
    task: str
    gravity: Vec3
    comment: tuple[str, ...] = ()


def _diag(x: float, y: float, z: float) -> Mat3:
    return ((x, 0.0, 0.0), (0.0, y, 0.0), (0.0, 0.0, z))


# --- PUMA 560 ---------------------------------------------------------------------------------
# Kinematics: the paper's Table 2 (d1 = 0; its d6 = 0.2 m is the tool offset, not a DH offset).
# Dynamics: Corke's Robotics Toolbox `models.DH.Puma560` (Armstrong et al. 1986 link inertias,
# Corke & Armstrong-Helouvry 1994 masses and centres of mass, rotor Jm and gear ratios G);
# tests/test_robot_model_toolbox.py checks them against the installed toolbox.
# Position limits: the toolbox `qlim` (real PUMA ranges). Velocity 4 rad/s and effort 40 Nm for
# every joint: the paper's Table 3 bounds.
_PI_2 = math.pi / 2
_PUMA_VEL = 4.0
_PUMA_EFF = 40.0

# fmt: off
PUMA560 = RobotSpec(
    name="puma560",
    description=(
        "PUMA 560, standard DH of the paper's Table 2 (d1 = 0) with a fixed tool frame 0.2 m "
        "along z6; masses, centres of mass, link and rotor inertias of Corke's Robotics Toolbox "
        "Puma560; armature = G^2 Jm; no friction."
    ),
    links=(
        DHLink(0.0, _PI_2, 0.0, 0.0, (0.0, 0.0, 0.0), _diag(0.0, 0.35, 0.0),
               math.radians(-160), math.radians(160), _PUMA_VEL, _PUMA_EFF, 200e-6, -62.6111),
        DHLink(0.4318, 0.0, 0.0, 17.4, (-0.3638, 0.006, 0.2275), _diag(0.13, 0.524, 0.539),
               math.radians(-45), math.radians(225), _PUMA_VEL, _PUMA_EFF, 200e-6, 107.815),
        DHLink(0.0203, -_PI_2, 0.15005, 4.8, (-0.0203, -0.0141, 0.070), _diag(0.066, 0.086, 0.0125),
               math.radians(-225), math.radians(45), _PUMA_VEL, _PUMA_EFF, 200e-6, -53.7063),
        DHLink(0.0, _PI_2, 0.4318, 0.82, (0.0, 0.019, 0.0), _diag(1.8e-3, 1.3e-3, 1.8e-3),
               math.radians(-110), math.radians(170), _PUMA_VEL, _PUMA_EFF, 33e-6, 76.0364),
        DHLink(0.0, -_PI_2, 0.0, 0.34, (0.0, 0.0, 0.0), _diag(0.3e-3, 0.4e-3, 0.3e-3),
               math.radians(-100), math.radians(100), _PUMA_VEL, _PUMA_EFF, 33e-6, 71.923),
        DHLink(0.0, 0.0, 0.0, 0.09, (0.0, 0.0, 0.032), _diag(0.15e-3, 0.15e-3, 0.04e-3),
               math.radians(-266), math.radians(266), _PUMA_VEL, _PUMA_EFF, 33e-6, 76.686),
    ),
    tip_frame="tool",
    tip_offset=(0.0, 0.0, 0.2),
    task="position",
    gravity=(0.0, 0.0, -9.81),
    comment=(
        "Position limits: Corke's Robotics Toolbox Puma560 qlim (real PUMA ranges).",
        "Velocity 4 rad/s and effort 40 Nm per joint: the paper's Table 3 bounds.",
        "Rotor inertia G^2 Jm is not expressible in URDF: see puma560.yaml (armature).",
    ),
)
# fmt: on


# --- 4-DOF planar arm -------------------------------------------------------------------------
# Kinematics: the paper's Table 4 (a = 0.3, 0.3, 0.2, 0.2 m; alpha = d = 0).
# Dynamics (the paper gives none; our choice): each link a uniform solid steel round bar
# (7850 kg/m^3, radius 0.02 m: 9.86 kg/m), a cylinder along the link, centre of mass at
# mid-link; masses 2.96, 2.96, 1.97, 1.97 kg. Heavy enough that the paper's torque bounds
# tau in [-0.3, 2] Nm are reached while the arm converges onto the circle (Fig. 5), light enough
# that the circle stays trackable inside them. The arm moves in the horizontal x-y plane with
# gravity along -z, perpendicular to the plane, so g(theta) = 0: the paper's tau in
# [-0.3, 2] Nm could not hold a 1 m arm against in-plane gravity (48 Nm at joint 1 with the
# arm stretched out level).
_BAR_DENSITY = 7850.0 * math.pi * 0.02**2  # kg/m: solid steel round bar, radius 0.02 m (9.86 kg/m)
_BAR_RADIUS = 0.02  # m


def _bar(length: float) -> DHLink:
    m = _BAR_DENSITY * length
    axial = 0.5 * m * _BAR_RADIUS**2
    transverse = m * (3.0 * _BAR_RADIUS**2 + length**2) / 12.0
    return DHLink(
        a=length,
        alpha=0.0,
        d=0.0,
        mass=m,
        # DH frame i sits at the far end of link i, so mid-link is -a/2 along x_i.
        com=(-0.5 * length, 0.0, 0.0),
        inertia=_diag(axial, transverse, transverse),
        lower=-math.pi,
        upper=math.pi,
        velocity=4.0,
        effort=2.0,
    )


PLANAR4 = RobotSpec(
    name="planar4",
    description=(
        "4-DOF planar arm of the paper's Table 4 (links 0.3, 0.3, 0.2, 0.2 m, joints about z), "
        "moving in the horizontal x-y plane (gravity -z, so g(theta) = 0); links are uniform "
        "steel bars of radius 0.02 m, 9.86 kg/m (our choice, the paper gives no dynamics)."
    ),
    links=tuple(_bar(length) for length in (0.3, 0.3, 0.2, 0.2)),
    tip_frame="tip",
    tip_offset=(0.0, 0.0, 0.0),
    task="xy",
    gravity=(0.0, 0.0, -9.81),
    comment=(
        "Masses and inertias are our choice: uniform steel bars (9.86 kg/m), radius 0.02 m, "
        "COM mid-link.",
        "Horizontal plane, gravity -z: g(theta) = 0 (tau in [-0.3, 2] Nm cannot lift the arm).",
        "Limits +-pi rad, 4 rad/s, 2 Nm; the paper's scenario bounds override them.",
    ),
)

ROBOTS: tuple[RobotSpec, ...] = (PUMA560, PLANAR4)


# --- rendering --------------------------------------------------------------------------------
def _num(x: float) -> str:
    """Shortest round-trip decimal for ``x``, without negative zero."""
    x = float(x)
    if x == 0.0:
        return "0"
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _vec(v: Vec3) -> str:
    return " ".join(_num(c) for c in v)


def _cos_sin(angle: float) -> tuple[float, float]:
    """cos and sin, exact for multiples of pi/2 so the files carry no 6e-17 residues."""
    quarter = angle / _PI_2
    k = round(quarter)
    if abs(quarter - k) < 1e-12:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[k % 4]
    return math.cos(angle), math.sin(angle)


def _dh_point(link: DHLink, p: Vec3) -> Vec3:
    """Point ``p`` of DH frame i expressed in the URDF frame of link i (before Tz Tx Rx)."""
    c, s = _cos_sin(link.alpha)
    x, y, z = p
    return (link.a + x, c * y - s * z, link.d + s * y + c * z)


def _origin(xyz: Vec3, roll: float) -> str:
    return f'<origin xyz="{_vec(xyz)}" rpy="{_num(roll)} 0 0"/>'


def render_urdf(spec: RobotSpec) -> str:
    """Return the URDF text of ``spec``."""
    out = [
        '<?xml version="1.0"?>',
        "<!-- Generated by scripts/gen_urdf.py from standard-DH tables; do not edit by hand. -->",
    ]
    out += [f"<!-- {line} -->" for line in spec.comment]
    out += [f'<robot name="{spec.name}">', '  <link name="base_link"/>']
    parent = "base_link"
    joint_origin = _origin((0.0, 0.0, 0.0), 0.0)
    for i, link in enumerate(spec.links, start=1):
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = link.inertia
        out += [
            f'  <joint name="joint{i}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{i}"/>',
            f"    {joint_origin}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_num(link.lower)}" upper="{_num(link.upper)}" '
            f'velocity="{_num(link.velocity)}" effort="{_num(link.effort)}"/>',
            "  </joint>",
            f'  <link name="link{i}">',
            "    <inertial>",
            f"      {_origin(_dh_point(link, link.com), link.alpha)}",
            f'      <mass value="{_num(link.mass)}"/>',
            f'      <inertia ixx="{_num(ixx)}" ixy="{_num(ixy)}" ixz="{_num(ixz)}" '
            f'iyy="{_num(iyy)}" iyz="{_num(iyz)}" izz="{_num(izz)}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent = f"link{i}"
        joint_origin = _origin(_dh_point(link, (0.0, 0.0, 0.0)), link.alpha)
    last = spec.links[-1]
    out += [
        f'  <joint name="{spec.tip_frame}_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{spec.tip_frame}"/>',
        f"    {_origin(_dh_point(last, spec.tip_offset), last.alpha)}",
        "  </joint>",
        f'  <link name="{spec.tip_frame}"/>',
        "</robot>",
    ]
    return "\n".join(out) + "\n"


def render_sidecar(spec: RobotSpec) -> str:
    """Return the YAML sidecar of ``spec`` (what URDF cannot carry), read by the loader."""
    out = [
        "# Generated by scripts/gen_urdf.py; do not edit by hand.",
        f"# Sidecar of {spec.name}.urdf, read by robot_model.RobotModel.",
        f"description: >-\n  {spec.description}",
        f"tip_frame: {spec.tip_frame}",
        f"task: {spec.task}",
        f"gravity: [{', '.join(_num(g) for g in spec.gravity)}]  # world frame [m/s^2]",
        "# Rotor inertia reflected to the joint side, G^2 * Jm [kg m^2], per joint name;",
        "# becomes pinocchio Model.armature (added to the diagonal of M).",
        "armature:",
    ]
    for i, link in enumerate(spec.links, start=1):
        note = ""
        if link.rotor_inertia:
            note = f"  # Jm = {_num(link.rotor_inertia)}, G = {_num(link.gear_ratio)}"
        out.append(f"  joint{i}: {_num(link.armature)}{note}")
    return "\n".join(out) + "\n"


def render_all(specs: tuple[RobotSpec, ...] = ROBOTS) -> dict[str, str]:
    """Return ``{file name: text}`` for every robot."""
    files: dict[str, str] = {}
    for spec in specs:
        files[f"{spec.name}.urdf"] = render_urdf(spec)
        files[f"{spec.name}.yaml"] = render_sidecar(spec)
    return files


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the process exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=DEFAULT_OUT_DIR,
        help="directory to write into (default: %(default)s)",
    )
    parser.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 if any file is missing or differs",
    )
    args = parser.parse_args(argv)

    stale = []
    for name, text in render_all().items():
        path: Path = args.out_dir / name
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current == text:
            continue
        if args.check:
            stale.append(path)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path}")
    if stale:
        print(
            "out of date (re-run scripts/gen_urdf.py): " + ", ".join(map(str, stale)),
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
