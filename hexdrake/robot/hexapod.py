"""The parametric hexapod (thesis Sections 2.1.2, 2.1.5, 2.4.2) and its URDF.

Frames: B is the torso (base link) frame, x forward, y left, z up. Each leg's
mounting frame C0 sits at `coxa_positions[i]`, rotated by `coxa_yaws[i]` about
B's z axis; the leg is a serial DH chain (Eq. 2.8-2.9) whose last frame origin
is the foot point F, the centre of the foot sphere.

Legs are ordered `LEG_NAMES` = left front, left middle, left rear, right front,
right middle, right rear; joints within a leg are coxa, femur, tibia.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexdrake.contract.frames import matmul_in_order, rot_x, rot_z, rotation_to_rpy
from hexdrake.robot.kinematics import leg_reach_to_point

LEG_NAMES: tuple[str, ...] = ("lf", "lm", "lr", "rf", "rm", "rr")
JOINT_NAMES: tuple[str, ...] = ("coxa", "femur", "tibia")
#: Tripod groups of Fig. 2.19 (indices into LEG_NAMES).
TRIPOD_GROUPS: tuple[tuple[int, int, int], tuple[int, int, int]] = ((0, 2, 4), (1, 3, 5))
#: The legs counter-clockwise around the body seen from above: lf, lm, lr, rr, rm, rf.
POLYGON_ORDER: np.ndarray = np.array([0, 1, 2, 5, 4, 3])
#: Row i: every leg in polygon order starting at leg i (each leg's own view, for networks shared by the legs).
LEG_RELATIVE_ORDER: np.ndarray = np.array(
    [np.roll(POLYGON_ORDER, -int(np.argsort(POLYGON_ORDER)[i])) for i in range(6)]
)


def _default_coxa_positions() -> list[list[float]]:
    return [
        [0.12, 0.06, 0.0],
        [0.0, 0.10, 0.0],
        [-0.12, 0.06, 0.0],
        [0.12, -0.06, 0.0],
        [0.0, -0.10, 0.0],
        [-0.12, -0.06, 0.0],
    ]


def _default_coxa_yaws() -> list[float]:
    d = math.radians
    return [d(45), d(90), d(135), d(-45), d(-90), d(-135)]


@dataclass
class HexapodParams:
    """Every physical and kinematic parameter of the robot (SI units, radians).

    Kinematics (Section 2.4.2, Table 2.3):
      coxa_positions: (6,3) m, coxa joint (leg mounting point) in B.
      coxa_yaws: (6,) rad, leg orientation about B's z axis.
      dh_theta, dh_d, dh_a, dh_alpha: (3,) DH parameters of coxa, femur, tibia
        (rad, m, m, rad). Defaults: coxa a=0.063 m alpha=-90 deg; femur a=0.100 m;
        tibia theta=90 deg, a=0.160 m.
      range_center_distance: m, horizontal distance from the coxa joint, along the
        leg's yaw, of the leg-range centre point (Fig. 2.4) when `range_centers`
        is not given explicitly.
      range_centers: optional (6,3) m, explicit range centre points in B; the z
        value is only used to place the robot's nominal stance.
      range_radius: m, radius of the leg-range cylinder (Fig. 2.4).
      default_torso_height: m, h_d of Eq. 2.1, torso above the mean foot target.
      default_leg_lift: m, h_d of Eq. 2.2, swing foot lift above the terrain.
    Body (masses in kg, lengths in m):
      torso_size: (3,) box (length, width, height); torso_mass.
      coxa_mass, femur_mass, tibia_mass; link_radius (cylinder radius of legs).
      foot_radius: sphere radius at the tibia tip; foot_mass.
    Actuation:
      joint_lower, joint_upper: (3,) rad limits of coxa, femur, tibia.
      effort_limit: N*m per servo; velocity_limit: rad/s.
      kp: N*m/rad, kd: N*m*s/rad, gains of the plant's implicit PD actuators.
      rotor_inertia: kg*m^2 and gear_ratio: together the servo's reflected
        inertia rotor_inertia * gear_ratio^2 (4e-3 kg*m^2 by default).
    Contact (compliant hydroelastic robot geometry):
      hydroelastic_modulus: Pa; hunt_crossley_dissipation: s/m; friction: mu.
      resolution_hint: m, mesh resolution of the compliant leg cylinders (the
        box torso's mesh does not depend on it).
      foot_resolution_hint: m, mesh resolution of the compliant foot spheres,
        which carry almost all contact: it sets both the foot's shape and the
        contact cost. At 4 cm the 1.5 cm sphere is an octahedron that slips off
        a rock's edge where a sphere rests on it (tests/test_collision.py); 2 cm
        keeps it a sphere to within 9 mm at edges, for 10 % more time per step.
    """

    coxa_positions: list[list[float]] = field(default_factory=_default_coxa_positions)
    coxa_yaws: list[float] = field(default_factory=_default_coxa_yaws)
    dh_theta: list[float] = field(default_factory=lambda: [0.0, 0.0, math.pi / 2])
    dh_d: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    dh_a: list[float] = field(default_factory=lambda: [0.063, 0.100, 0.160])
    dh_alpha: list[float] = field(default_factory=lambda: [-math.pi / 2, 0.0, 0.0])
    range_center_distance: float = 0.18
    range_centers: list[list[float]] | None = None
    range_radius: float = 0.05
    default_torso_height: float = 0.12
    default_leg_lift: float = 0.035
    torso_size: list[float] = field(default_factory=lambda: [0.30, 0.16, 0.05])
    torso_mass: float = 1.2
    coxa_mass: float = 0.05
    femur_mass: float = 0.08
    tibia_mass: float = 0.06
    foot_mass: float = 0.01
    link_radius: float = 0.012
    foot_radius: float = 0.015
    joint_lower: list[float] = field(
        default_factory=lambda: [math.radians(-80), math.radians(-100), math.radians(-140)]
    )
    joint_upper: list[float] = field(default_factory=lambda: [math.radians(80), math.radians(100), math.radians(80)])
    effort_limit: float = 2.5
    velocity_limit: float = 8.0
    kp: float = 15.0
    kd: float = 0.3
    rotor_inertia: float = 1e-7
    gear_ratio: float = 200.0
    hydroelastic_modulus: float = 5e6
    hunt_crossley_dissipation: float = 5.0
    friction: float = 0.9
    resolution_hint: float = 0.04
    foot_resolution_hint: float = 0.02

    def __post_init__(self) -> None:
        self.validate()

    # ----------------------------------------------------------------- checks
    def validate(self) -> None:
        def shape(name: str, value, expected: tuple[int, ...]) -> None:
            arr = np.asarray(value, dtype=float)
            if arr.shape != expected:
                raise ValueError(f"HexapodParams.{name}: expected shape {expected}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"HexapodParams.{name}: values must be finite")

        shape("coxa_positions", self.coxa_positions, (6, 3))
        shape("coxa_yaws", self.coxa_yaws, (6,))
        for name in ("dh_theta", "dh_d", "dh_a", "dh_alpha", "joint_lower", "joint_upper"):
            shape(name, getattr(self, name), (3,))
        shape("torso_size", self.torso_size, (3,))
        if self.range_centers is not None:
            shape("range_centers", self.range_centers, (6, 3))
        positive = (
            "range_radius",
            "default_torso_height",
            "torso_mass",
            "coxa_mass",
            "femur_mass",
            "tibia_mass",
            "foot_mass",
            "link_radius",
            "foot_radius",
            "effort_limit",
            "velocity_limit",
            "kp",
            "hydroelastic_modulus",
            "resolution_hint",
            "foot_resolution_hint",
            "gear_ratio",
            "range_center_distance",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"HexapodParams.{name}: must be > 0, got {getattr(self, name)}")
        for name in ("kd", "rotor_inertia", "hunt_crossley_dissipation", "default_leg_lift", "friction"):
            if getattr(self, name) < 0:
                raise ValueError(f"HexapodParams.{name}: must be >= 0, got {getattr(self, name)}")
        if np.any(np.asarray(self.torso_size) <= 0):
            raise ValueError(f"HexapodParams.torso_size: all entries must be > 0, got {self.torso_size}")
        if np.any(np.asarray(self.dh_a) < 0):
            raise ValueError(f"HexapodParams.dh_a: link lengths must be >= 0, got {self.dh_a}")
        if np.any(np.asarray(self.joint_lower) >= np.asarray(self.joint_upper)):
            raise ValueError("HexapodParams.joint_lower must be < joint_upper for every joint")
        # The feet must reach the ground at the nominal stance, or the robot cannot stand.
        reach_error = leg_reach_to_point(self, self.nominal_feet_B())
        if np.max(reach_error) > 1e-3:
            worst = int(np.argmax(reach_error))
            raise ValueError(
                f"HexapodParams: leg {LEG_NAMES[worst]} cannot reach its nominal foot position "
                f"{np.round(self.nominal_feet_B()[worst], 3).tolist()} (short by {reach_error[worst]:.3f} m); "
                f"lengthen dh_a (now {self.dh_a}) or lower default_torso_height "
                f"(now {self.default_torso_height}) / range_center_distance (now {self.range_center_distance})"
            )

    # ----------------------------------------------------------- derived data
    @property
    def dh(self) -> np.ndarray:
        """(3,4) rows [theta, d, a, alpha] for coxa, femur, tibia."""
        return np.column_stack([self.dh_theta, self.dh_d, self.dh_a, self.dh_alpha]).astype(float)

    def range_centers_B(self) -> np.ndarray:
        """(6,3) m leg-range centre points in B (Fig. 2.4)."""
        if self.range_centers is not None:
            return np.asarray(self.range_centers, dtype=float)
        mounts = np.asarray(self.coxa_positions, dtype=float)
        yaws = np.asarray(self.coxa_yaws, dtype=float)
        centers = mounts.copy()
        centers[:, 0] += self.range_center_distance * np.cos(yaws)
        centers[:, 1] += self.range_center_distance * np.sin(yaws)
        centers[:, 2] = -self.default_torso_height + self.foot_radius
        return centers

    def nominal_feet_B(self) -> np.ndarray:
        """(6,3) m foot points of the nominal stance: range centres on flat ground."""
        return self.range_centers_B()

    @property
    def total_mass(self) -> float:
        return self.torso_mass + 6 * (self.coxa_mass + self.femur_mass + self.tibia_mass + self.foot_mass)

    # ------------------------------------------------------------------- URDF
    def to_urdf(self, name: str = "hexapod") -> str:
        """URDF text that both Drake's Parser and pybullet load.

        Collision shapes are primitives (box torso, cylinder legs, sphere feet)
        tagged compliant-hydroelastic for Drake; effort and velocity limits and
        `drake:controller_gains` make the joints position-controlled servos.
        """
        return _UrdfWriter(self).write(name)


def _fmt(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


class _UrdfWriter:
    def __init__(self, params: HexapodParams):
        self.p = params
        self.lines: list[str] = []

    def _origin(self, xyz, R=None) -> str:
        rpy = (0.0, 0.0, 0.0) if R is None else rotation_to_rpy(R)
        return f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>'

    def _proximity(self, resolution_hint: float | None = None) -> str:
        p = self.p
        hint = p.resolution_hint if resolution_hint is None else resolution_hint
        return (
            "<drake:proximity_properties>"
            "<drake:compliant_hydroelastic/>"
            f'<drake:hydroelastic_modulus value="{p.hydroelastic_modulus:.12g}"/>'
            f'<drake:mesh_resolution_hint value="{hint:.12g}"/>'
            f'<drake:hunt_crossley_dissipation value="{p.hunt_crossley_dissipation:.12g}"/>'
            f'<drake:mu_dynamic value="{p.friction:.12g}"/>'
            f'<drake:mu_static value="{p.friction:.12g}"/>'
            "</drake:proximity_properties>"
        )

    def _inertial(self, mass: float, com, inertia_diag, R=None) -> str:
        I = np.diag(inertia_diag)
        if R is not None:
            I = matmul_in_order(matmul_in_order(R, I), R.T)
        return (
            f'<inertial>{self._origin(com)}<mass value="{mass:.12g}"/>'
            f'<inertia ixx="{I[0, 0]:.12g}" ixy="{I[0, 1]:.12g}" ixz="{I[0, 2]:.12g}" '
            f'iyy="{I[1, 1]:.12g}" iyz="{I[1, 2]:.12g}" izz="{I[2, 2]:.12g}"/></inertial>'
        )

    def _segment_link(self, name: str, mass: float, end, collide: bool, shorten: float = 0.0) -> str:
        """A link drawn as a cylinder from its frame origin to `end` (link frame)."""
        end = np.asarray(end, dtype=float)
        length = math.sqrt(float(end[0] * end[0] + end[1] * end[1] + end[2] * end[2]))
        r = self.p.link_radius
        parts = [f'<link name="{name}">']
        if length < 1e-9:
            parts.append(self._inertial(mass, [0, 0, 0], [1e-6, 1e-6, 1e-6]))
            parts.append("</link>")
            return "".join(parts)
        axis = end / length
        # Rotation taking the cylinder's z axis onto the segment direction.
        z = np.array([0.0, 0.0, 1.0])
        v = np.cross(z, axis)
        c = float(axis[2])  # z . axis
        if math.sqrt(float(v[0] * v[0] + v[1] * v[1])) < 1e-12:  # v = z x axis has no z
            R = np.eye(3) if c > 0 else rot_x(math.pi)
        else:
            vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
            R = np.eye(3) + vx + matmul_in_order(vx, vx) * (1.0 / (1.0 + c))
        mid = end / 2
        i_axial = 0.5 * mass * r * r
        i_trans = mass * (3 * r * r + length * length) / 12
        parts.append(self._inertial(mass, mid, [i_trans, i_trans, i_axial], R))
        parts.append(
            f'<visual>{self._origin(mid, R)}<geometry><cylinder radius="{r:.12g}" '
            f'length="{length:.12g}"/></geometry><material name="leg"/></visual>'
        )
        if collide:
            c_len = max(length - shorten, 1e-3)
            c_mid = axis * (c_len / 2)
            parts.append(
                f'<collision name="{name}_collision">{self._origin(c_mid, R)}<geometry>'
                f'<cylinder radius="{r:.12g}" length="{c_len:.12g}"/></geometry>'
                f"{self._proximity()}</collision>"
            )
        parts.append("</link>")
        return "".join(parts)

    def write(self, robot_name: str) -> str:
        p = self.p
        L = self.lines
        L.append('<?xml version="1.0"?>')
        L.append(f'<robot name="{robot_name}" xmlns:drake="http://drake.mit.edu">')
        L.append('<material name="torso"><color rgba="0.25 0.35 0.55 1"/></material>')
        L.append('<material name="leg"><color rgba="0.8 0.8 0.82 1"/></material>')
        L.append('<material name="foot"><color rgba="0.15 0.15 0.15 1"/></material>')
        lx, ly, lz = p.torso_size
        L.append('<link name="torso">')
        L.append(
            self._inertial(
                p.torso_mass,
                [0, 0, 0],
                [
                    p.torso_mass * (ly**2 + lz**2) / 12,
                    p.torso_mass * (lx**2 + lz**2) / 12,
                    p.torso_mass * (lx**2 + ly**2) / 12,
                ],
            )
        )
        L.append(
            f'<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="{_fmt(p.torso_size)}"/>'
            '</geometry><material name="torso"/></visual>'
        )
        L.append(
            f'<collision name="torso_collision"><origin xyz="0 0 0" rpy="0 0 0"/><geometry>'
            f'<box size="{_fmt(p.torso_size)}"/></geometry>{self._proximity()}</collision>'
        )
        L.append("</link>")
        dh = p.dh
        masses = (p.coxa_mass, p.femur_mass, p.tibia_mass)
        for leg, leg_name in enumerate(LEG_NAMES):
            parent = "torso"
            # Static part of joint k's origin: the previous DH link's Tz(d)Tx(a)Rx(alpha), then Rz(theta_k).
            prev_xyz = np.asarray(p.coxa_positions[leg], dtype=float)
            prev_R = rot_z(p.coxa_yaws[leg])
            for k, joint in enumerate(JOINT_NAMES):
                theta, d, a, alpha = dh[k]
                link = f"{leg_name}_{joint}"
                jname = f"{leg_name}_{joint}_joint"
                R_joint = matmul_in_order(prev_R, rot_z(theta))
                L.append(
                    f'<joint name="{jname}" type="revolute"><parent link="{parent}"/>'
                    f'<child link="{link}"/>{self._origin(prev_xyz, R_joint)}<axis xyz="0 0 1"/>'
                    f'<limit lower="{p.joint_lower[k]:.12g}" upper="{p.joint_upper[k]:.12g}" '
                    f'effort="{p.effort_limit:.12g}" velocity="{p.velocity_limit:.12g}"/>'
                    f'<dynamics damping="0" friction="0"/></joint>'
                )
                end = np.array([a, 0.0, d])
                is_tibia = k == 2
                # Coxa links sit inside the torso's envelope, so they get no collision shape.
                L.append(
                    self._segment_link(link, masses[k], end, collide=k > 0, shorten=p.foot_radius if is_tibia else 0.0)
                )
                L.append(
                    f'<transmission name="{jname}_transmission"><type>transmission_interface/'
                    f'SimpleTransmission</type><joint name="{jname}"><hardwareInterface>'
                    f"PositionJointInterface</hardwareInterface></joint>"
                    f'<actuator name="{jname}_actuator"><mechanicalReduction>1</mechanicalReduction>'
                    f'<drake:rotor_inertia value="{p.rotor_inertia:.12g}"/>'
                    f'<drake:gear_ratio value="{p.gear_ratio:.12g}"/>'
                    f'<drake:controller_gains p="{p.kp:.12g}" d="{p.kd:.12g}"/>'
                    f"</actuator></transmission>"
                )
                parent = link
                prev_xyz = end
                prev_R = rot_x(alpha)
            foot = f"{leg_name}_foot"
            r = p.foot_radius
            i_foot = 0.4 * p.foot_mass * r * r
            L.append(
                f'<joint name="{leg_name}_foot_joint" type="fixed"><parent link="{parent}"/>'
                f'<child link="{foot}"/>{self._origin(prev_xyz, prev_R)}</joint>'
            )
            L.append(
                f'<link name="{foot}">{self._inertial(p.foot_mass, [0, 0, 0], [i_foot] * 3)}'
                f'<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{r:.12g}"/>'
                f'</geometry><material name="foot"/></visual>'
                f'<collision name="{foot}_collision"><origin xyz="0 0 0" rpy="0 0 0"/><geometry>'
                f'<sphere radius="{r:.12g}"/></geometry>{self._proximity(p.foot_resolution_hint)}'
                "</collision></link>"
            )
        L.append("</robot>")
        return "\n".join(L) + "\n"


def joint_names() -> list[str]:
    """The 18 joint names in the canonical (leg-major) order."""
    return [f"{leg}_{j}_joint" for leg in LEG_NAMES for j in JOINT_NAMES]
