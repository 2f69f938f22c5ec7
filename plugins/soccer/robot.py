"""An AIBO ERS-7-like quadruped as MJCF fragments, generated in Python (no mujoco import here).

Body frame of the trunk: x forward, y left, z up; the origin is the midpoint of the four
shoulder/hip joints (all at z = 0). Legs are named FL, FR, RL, RR; each has three hinges

- ``J1`` rotator (swings the leg fore/aft), ``J2`` abductor (swings it outward), ``J3`` knee,

in that order inside one body chain (J2's axis turns with J1). Angles follow a *canonical*
convention shared by all four legs, mirrored per leg so that one inverse kinematics serves all
(``pgrc_plugins.soccer.gait.leg_ik``): in leg coordinates x_c = s_x·x, y_c = s_y·y (s_x = +1 front,
−1 rear; s_y = +1 left, −1 right),

- J1 > 0 swings the paw toward +x_c (front legs forward, rear legs backward),
- J2 > 0 swings the paw outward,
- J3 > 0 flexes the knee, moving the paw toward +x_c relative to the thigh (front elbows point
  backward, rear knees forward, as on the ERS-7).

A rotation about canonical axis a is a rotation about s_x·s_y·M·a in the body frame
(M = diag(s_x, s_y, 1), an axial vector), which gives the axes written below.

Head: ``tilt1`` at the neck pivot (20 mm ahead of and 2.5 mm above the shoulders; < 0 leans the
neck forward/down), ``pan`` at the top of the 80 mm neck (> 0 looks left), ``tilt2`` at the same
point (> 0 nose up). The head carries a skull box, a muzzle and a ``chin`` geom (used to trap the
ball) and a ``head_front`` geom (used to kick it).

Actuators are position servos, one per joint, in the order of ``JOINT_NAMES``; the servo speed
limits are not in the MJCF: the controller enforces them (``SERVO_SPEED``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

LEGS = ("FL", "FR", "RL", "RR")
LEG_JOINTS = ("J1", "J2", "J3")
HEAD_JOINTS = ("tilt1", "pan", "tilt2")
JOINT_NAMES = tuple(f"{leg}_{j}" for leg in LEGS for j in LEG_JOINTS) + HEAD_JOINTS

#: Leg mirror signs (s_x, s_y) of FL, FR, RL, RR.
LEG_SIGNS = ((1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass(frozen=True)
class RobotGeometry:
    """Dimensions (m), masses (kg) and servo settings; defaults from Sony's ERS-7 model data."""

    thigh: float = 0.0695  # J2 → knee
    shin_front: float = 0.0774  # knee → paw center
    shin_rear: float = 0.0831
    paw_radius: float = 0.0117
    shoulder_to_hip: float = 0.130  # x distance between front and rear leg joints
    width: float = 0.134  # y distance between left and right leg joints
    neck_length: float = 0.080
    neck_ahead: float = 0.020  # neck pivot ahead of the shoulders
    neck_above: float = 0.0025
    trunk_mass: float = 0.98
    neck_mass: float = 0.05
    head_mass: float = 0.15
    chin_mass: float = 0.02
    thigh_mass: float = 0.06
    shin_mass: float = 0.035
    paw_mass: float = 0.005
    leg_kp: float = 14.0  # N·m/rad
    leg_kv: float = 0.12  # N·m·s/rad
    leg_force: float = 1.6  # N·m, servo torque limit
    head_kp: float = 8.0
    head_kv: float = 0.06
    head_force: float = 1.0
    damping: float = 0.02
    armature: float = 0.0005
    paw_friction: float = 1.0

    def shoulder(self, leg: int) -> tuple[float, float, float]:
        """Position of leg ``leg``'s J1/J2 joints in the trunk frame."""
        sx, sy = LEG_SIGNS[leg]
        return (sx * self.shoulder_to_hip / 2, sy * self.width / 2, 0.0)

    def shin(self, leg: int) -> float:
        return self.shin_front if LEG_SIGNS[leg][0] > 0 else self.shin_rear

    @property
    def mass(self) -> float:
        legs = 4 * (self.thigh_mass + self.shin_mass + self.paw_mass)
        return self.trunk_mass + self.neck_mass + self.head_mass + self.chin_mass + legs


#: Joint ranges in degrees (ERS-7). Front/rear J1 differ; the canonical convention keeps them as given.
JOINT_RANGE_DEG = {
    "J1_front": (-115.0, 130.0),
    "J1_rear": (-130.0, 115.0),
    "J2": (-10.0, 88.0),
    "J3": (-25.0, 122.0),
    "tilt1": (-75.0, 0.0),
    "pan": (-88.0, 88.0),
    "tilt2": (-15.0, 45.0),
}

#: Servo speed limits (rad/s), enforced by the controller.
SERVO_SPEED = {"J1": 4.9, "J2": 5.3, "J3": 5.3, "tilt1": 3.2, "pan": 10.1, "tilt2": 5.8}


def joint_range(joint: str) -> tuple[float, float]:
    """(low, high) in radians for a name of ``JOINT_NAMES``."""
    if joint in HEAD_JOINTS:
        lo, hi = JOINT_RANGE_DEG[joint]
    else:
        leg, j = joint.split("_")
        key = f"J1_{'front' if leg[0] == 'F' else 'rear'}" if j == "J1" else j
        lo, hi = JOINT_RANGE_DEG[key]
    return math.radians(lo), math.radians(hi)


def joint_speed(joint: str) -> float:
    """Servo speed limit (rad/s) of a joint of ``JOINT_NAMES``."""
    return SERVO_SPEED[joint.split("_")[-1]]


#: Robot geoms that can touch the ball (every geom but the visual ones), in model order: the ball
#: contact probe has one MuJoCo contact sensor per name (``field.scene_xml``).
BALL_CONTACT_GEOMS = (
    "trunk",
    "neck",
    "skull",
    "head_front",
    "chin",
    *(f"{leg}_{part}" for leg in LEGS for part in ("shoulder", "thigh", "shin", "paw")),
)


def _vec(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _leg_axes(leg: int) -> tuple[str, str, str]:
    """Body-frame axes of J1, J2, J3 (see the module docstring for the mirror rule)."""
    sx, sy = LEG_SIGNS[leg]
    pitch = _vec(0, -sx, 0)  # canonical (0, −1, 0): positive swings the paw toward +x_c
    roll = _vec(sy, 0, 0)  # canonical (1, 0, 0): positive swings the paw outward
    return pitch, roll, pitch


def _range_attr(joint: str) -> str:
    lo, hi = joint_range(joint)
    return f'range="{lo:.5f} {hi:.5f}"'


def _leg_xml(g: RobotGeometry, leg: int) -> str:
    name = LEGS[leg]
    a1, a2, a3 = _leg_axes(leg)
    shin = g.shin(leg)
    return f"""
      <body name="{name}_thigh" pos="{_vec(*g.shoulder(leg))}">
        <joint name="{name}_J1" axis="{a1}" {_range_attr(name + '_J1')}/>
        <joint name="{name}_J2" axis="{a2}" {_range_attr(name + '_J2')}/>
        <geom name="{name}_shoulder" type="sphere" size="0.016" mass="0.001" material="robot_dark" class="ball_only"/>
        <geom name="{name}_thigh" type="capsule" fromto="0 0 0 0 0 {-g.thigh:.5f}" size="0.013" mass="{g.thigh_mass}" material="robot_white" class="ball_only"/>
        <body name="{name}_shin" pos="0 0 {-g.thigh:.5f}">
          <joint name="{name}_J3" axis="{a3}" {_range_attr(name + '_J3')}/>
          <geom name="{name}_shin" type="capsule" fromto="0 0 0 0 0 {-(shin - g.paw_radius):.5f}" size="0.009" mass="{g.shin_mass}" material="robot_white" class="ball_only"/>
          <geom name="{name}_paw" class="paw" pos="0 0 {-shin:.5f}" size="{g.paw_radius}" mass="{g.paw_mass}"/>
        </body>
      </body>"""


def _head_xml(g: RobotGeometry) -> str:
    pivot = (g.shoulder_to_hip / 2 + g.neck_ahead, 0.0, g.neck_above)
    return f"""
      <body name="neck" pos="{_vec(*pivot)}">
        <joint name="tilt1" axis="0 -1 0" {_range_attr('tilt1')}/>
        <geom name="neck" type="capsule" fromto="0 0 0 0 0 {g.neck_length}" size="0.016" mass="{g.neck_mass}" material="robot_dark" class="ball_only"/>
        <body name="head" pos="0 0 {g.neck_length}">
          <joint name="pan" axis="0 0 1" {_range_attr('pan')}/>
          <joint name="tilt2" axis="0 -1 0" {_range_attr('tilt2')}/>
          <geom name="skull" type="box" pos="0.02 0 0.015" size="0.042 0.038 0.032" mass="{g.head_mass * 0.7:.4f}" material="robot_white"/>
          <geom name="head_front" type="box" pos="0.07 0 0.0" size="0.012 0.03 0.022" mass="{g.head_mass * 0.3:.4f}" material="robot_dark"/>
          <geom name="chin" type="box" pos="0.05 0 -0.027" size="0.028 0.022 0.008" mass="{g.chin_mass}" material="robot_dark"/>
          <geom name="ear_l" type="box" pos="0.0 0.042 0.03" size="0.02 0.004 0.012" mass="0.001" material="robot_dark" class="visual"/>
          <geom name="ear_r" type="box" pos="0.0 -0.042 0.03" size="0.02 0.004 0.012" mass="0.001" material="robot_dark" class="visual"/>
          <site name="chin_tip" pos="0.078 0 -0.027" size="0.004"/>
        </body>
      </body>"""


def robot_defaults_xml(g: RobotGeometry = RobotGeometry()) -> str:
    """``<default>`` classes of the robot (joint damping/armature, paw contact).

    Collision bits: the robot's geoms have contype 2; the floor and goals contype 1 (conaffinity
    0); the ball contype 4, conaffinity 3. Trunk, head and paws (conaffinity 1) touch the floor;
    legs and neck (class ``ball_only``) touch only the ball, which saves narrow-phase tests
    that a walking robot never needs (a fall still lands on the trunk and head).
    """
    return f"""
    <default class="robot">
      <joint type="hinge" damping="{g.damping}" armature="{g.armature}" limited="true"/>
      <geom contype="2" conaffinity="1" condim="3" friction="0.6 0.005 0.0001"/>
      <default class="ball_only">
        <geom conaffinity="0"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0"/>
      </default>
      <default class="paw">
        <geom type="sphere" priority="1" friction="{g.paw_friction} 0.005 0.0001" material="robot_dark"/>
      </default>
    </default>"""


def robot_materials_xml() -> str:
    return """
    <material name="robot_white" rgba="0.92 0.92 0.9 1" specular="0.4" shininess="0.5"/>
    <material name="robot_dark" rgba="0.18 0.18 0.2 1" specular="0.3"/>"""


def robot_body_xml(g: RobotGeometry = RobotGeometry(), pos: tuple[float, float, float] = (0, 0, 0.11)) -> str:
    """The ``<body name="trunk">`` subtree with a free joint, to place in ``<worldbody>``."""
    legs = "".join(_leg_xml(g, i) for i in range(4))
    half_len = g.shoulder_to_hip / 2 + 0.03
    return f"""
    <body name="trunk" pos="{_vec(*pos)}" childclass="robot">
      <freejoint name="root"/>
      <geom name="trunk" type="box" pos="0 0 0.012" size="{half_len:.4f} 0.048 0.038" mass="{g.trunk_mass}" material="robot_white"/>
      <geom name="back" type="box" pos="-0.01 0 0.05" size="{half_len - 0.03:.4f} 0.035 0.004" mass="0.001" material="robot_dark" class="visual"/>
      <site name="imu" pos="0 0 0" size="0.005"/>
      <light name="robot_spot" mode="trackcom" pos="0.4 -0.4 2.0" dir="-0.2 0.2 -1" diffuse="0.3 0.3 0.3" cutoff="35" exponent="1" castshadow="false"/>{_head_xml(g)}{legs}
    </body>"""


def robot_ball_sensors_xml() -> str:
    """One ``<contact>`` sensor per ``BALL_CONTACT_GEOMS`` name: the net force (world frame) of that
    geom's contacts with the ball, computed by MuJoCo in each step (the kick's striker probe)."""
    return "\n".join(
        f'    <contact name="ball_{g}" geom1="{g}" geom2="ball" data="force" reduce="netforce"/>' for g in BALL_CONTACT_GEOMS
    )


def robot_actuator_xml(g: RobotGeometry = RobotGeometry()) -> str:
    """One ``<position>`` servo per joint of ``JOINT_NAMES``, in that order."""
    lines = []
    for j in JOINT_NAMES:
        head = j in HEAD_JOINTS
        kp, kv, f = (g.head_kp, g.head_kv, g.head_force) if head else (g.leg_kp, g.leg_kv, g.leg_force)
        lo, hi = joint_range(j)
        lines.append(
            f'    <position name="{j}" joint="{j}" kp="{kp}" kv="{kv}" ctrlrange="{lo:.5f} {hi:.5f}" '
            f'forcerange="{-f} {f}"/>'
        )
    return "\n".join(lines)
