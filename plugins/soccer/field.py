"""The soccer field, the goals, the ball and the whole scene as one MJCF string.

Field frame (= MuJoCo's world frame; every accessor of ``SoccerWorld`` uses it): the origin is
the robot's nominal start, x its initial heading, y to its left, z up. The 540 × 360 cm field is
placed so that the opponent goal is to the robot's left, as in the paper's task:

- the opponent goal line is y = +1.5 m, goal mouth centered at x = 0.5 m (posts at x = 0.1 and
  0.9 m, 80 cm apart);
- the field's long axis is along y: x ∈ [−1.3, 2.3] m, y ∈ [−3.9, 1.5] m, center (0.5, −1.2);
- the own goal line is y = −3.9 m.

The ball is a hollow 42 mm sphere (≈45 g, inertia 2/3·m·r²) with condim 6 and rolling friction
0.0025 (m; 0.002–0.003 is a plastic ball on carpet): a ball rolling at 1 m/s goes 1.43 m (0.005 gave 0.73 m, too short
for a head kick to reach a goal 1.3–1.5 m away). Its contacts use solref (6 ms, damping ratio 0.4):
an AIBO ball is a bouncy hollow plastic shell, and a damping ratio of 1 made every hit inelastic;
0.4 gives a coefficient of restitution of about 0.35 in a 0.3 m drop on the carpet (0.3 gives 0.68;
0.2 gains energy and is unusable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from dataclasses import field as _field  # `field` is shadowed inside SceneOptions

from .robot import (
    RobotGeometry,
    robot_actuator_xml,
    robot_ball_sensors_xml,
    robot_body_xml,
    robot_defaults_xml,
    robot_materials_xml,
)


@dataclass(frozen=True)
class FieldGeometry:
    """Field, goal and ball dimensions (m, kg) in the field frame described in the module."""

    length: float = 5.4  # along y (goal to goal)
    width: float = 3.6  # along x
    goal_center: tuple[float, float] = (0.5, 1.5)  # opponent goal mouth center
    goal_width: float = 0.8
    goal_depth: float = 0.3
    goal_height: float = 0.3
    post_radius: float = 0.025
    line_width: float = 0.025
    margin: float = 0.3  # carpet beyond the lines, up to the border walls
    ball_radius: float = 0.042
    ball_mass: float = 0.045
    ball_slide_friction: float = 0.5
    ball_roll_friction: float = 0.0025  # rolling ball: 1 m/s → 1.43 m (0.005 gave 0.73 m)
    ball_solref_time: float = 0.006  # ≥ 2 timesteps of 2 ms
    ball_solref_damping: float = 0.4  # damping ratio < 1: a bouncy hollow shell (see the module docstring)

    @property
    def center(self) -> tuple[float, float]:
        return (self.goal_center[0], self.goal_center[1] - self.length / 2)

    @property
    def own_goal_center(self) -> tuple[float, float]:
        return (self.goal_center[0], self.goal_center[1] - self.length)


def _box(name: str, pos, size, material: str, collide: bool, yaw: float = 0.0) -> str:
    col = 'contype="1" conaffinity="0"' if collide else 'contype="0" conaffinity="0" group="1"'
    p = " ".join(f"{v:.5g}" for v in pos)
    s = " ".join(f"{v:.5g}" for v in size)
    euler = f' euler="0 0 {yaw:.5g}"' if yaw else ""
    return f'    <geom name="{name}" type="box" pos="{p}" size="{s}"{euler} material="{material}" {col}/>\n'


def _lines_xml(f: FieldGeometry) -> str:
    """Boundary, halfway line, center circle and penalty boxes as thin visual boxes."""
    cx, cy = f.center
    hw, hl, t, z = f.width / 2, f.length / 2, f.line_width / 2, 0.0005
    out = [
        _box("line_left", (cx - hw, cy, z), (t, hl + t, z), "line", False),
        _box("line_right", (cx + hw, cy, z), (t, hl + t, z), "line", False),
        _box("line_opp", (cx, cy + hl, z), (hw + t, t, z), "line", False),
        _box("line_own", (cx, cy - hl, z), (hw + t, t, z), "line", False),
        _box("line_half", (cx, cy, z), (hw, t, z), "line", False),
    ]
    box_w, box_d = 1.3 / 2, 0.65  # penalty area: 130 cm wide, 65 cm deep
    for side, sgn in (("opp", 1), ("own", -1)):
        gy = cy + sgn * hl
        out.append(_box(f"pen_{side}_front", (cx, gy - sgn * box_d, z), (box_w + t, t, z), "line", False))
        for k, sx in (("l", -1), ("r", 1)):
            out.append(_box(f"pen_{side}_{k}", (cx + sx * box_w, gy - sgn * box_d / 2, z), (t, box_d / 2, z), "line", False))
    radius, n = 0.18, 24
    seg = 2 * radius * math.sin(math.pi / n)
    for i in range(n):
        a = 2 * math.pi * (i + 0.5) / n
        out.append(
            _box(f"circle_{i}", (cx + radius * math.cos(a), cy + radius * math.sin(a), z), (t, seg / 2 + 0.002, z), "line", False, yaw=a)
        )
    return "".join(out)


def _goal_xml(f: FieldGeometry, name: str, center: tuple[float, float], inward: float, material: str) -> str:
    """Posts, crossbar, back and side walls of one goal; ``inward`` = +1 if the field is at +y."""
    gx, gy = center
    r, hw, d, h = f.post_radius, f.goal_width / 2, f.goal_depth, f.goal_height
    back = gy - inward * d
    out = []
    for k, sx in (("l", -1), ("r", 1)):
        out.append(
            f'    <geom name="{name}_post_{k}" type="cylinder" pos="{gx + sx * (hw + r):.5g} {gy:.5g} {h / 2:.5g}" '
            f'size="{r} {h / 2}" material="{material}" contype="1" conaffinity="0"/>\n'
        )
        out.append(_box(f"{name}_side_{k}", (gx + sx * (hw + r), (gy + back) / 2, h / 2), (0.01, d / 2, h / 2), "net", True))
    out.append(_box(f"{name}_back", (gx, back, h / 2), (hw + 2 * r, 0.01, h / 2), "net", True))
    out.append(_box(f"{name}_bar", (gx, gy, h + r / 2), (hw + 2 * r, r / 2, r / 2), material, True))
    out.append(_box(f"{name}_floor", (gx, (gy + back) / 2, 0.0006), (hw, d / 2, 0.0005), material + "_floor", False))
    return "".join(out)


def _walls_xml(f: FieldGeometry) -> str:
    """Low border walls around the carpet, so a ball kicked out stays near the field."""
    cx, cy = f.center
    hw, hl, h = f.width / 2 + f.margin, f.length / 2 + f.margin + f.goal_depth, 0.05
    return "".join(
        [
            _box("wall_left", (cx - hw, cy, h), (0.01, hl, h), "wall", True),
            _box("wall_right", (cx + hw, cy, h), (0.01, hl, h), "wall", True),
            _box("wall_opp", (cx, cy + hl, h), (hw, 0.01, h), "wall", True),
            _box("wall_own", (cx, cy - hl, h), (hw, 0.01, h), "wall", True),
        ]
    )


def _ball_xml(f: FieldGeometry, pos: tuple[float, float]) -> str:
    inertia = 2.0 / 3.0 * f.ball_mass * f.ball_radius**2  # thin hollow shell
    return f"""
    <body name="ball" pos="{pos[0]} {pos[1]} {f.ball_radius}">
      <freejoint name="ball"/>
      <inertial pos="0 0 0" mass="{f.ball_mass}" diaginertia="{inertia:.4g} {inertia:.4g} {inertia:.4g}"/>
      <geom name="ball" type="sphere" size="{f.ball_radius}" material="ball" contype="4" conaffinity="3" condim="6"
            friction="{f.ball_slide_friction} 0.003 {f.ball_roll_friction}" solref="{f.ball_solref_time} {f.ball_solref_damping}" priority="2"/>
    </body>"""


@dataclass(frozen=True)
class HeadBallContact:
    """The contact of the striking head geoms with the ball, as explicit MuJoCo contact pairs.

    Without them the ball's own contact (``FieldGeometry.ball_solref_*``, priority 2) wins every
    robot–ball contact: stiff (6 ms), bouncy (damping ratio 0.4) and with the carpet's sliding
    friction 0.5 — the kick's outcome then jumped between kicks 0.0025 half-widths apart (contact
    chaos: docs/soccer-world.md, "A kick a learner can climb"). The pairs give ``geoms`` (the skull
    and the head front, what a head kick strikes with) a softer (20 ms), critically damped contact
    with a wide impedance transition, and the sliding friction of hard plastic on the ball's hard
    shell (0.2, no rolling or spin friction): most of the chaos was stick–slip while the head front
    presses the ball into the carpet. The chin keeps the ball's own contact, which traps it (with
    0.2 the trap fails). The pairs' friction is scaled per experiment like the ball's
    (``SoccerWorld.reset``'s ``friction_scale``). ``geoms=()``: no pairs (the world before).
    """

    geoms: tuple[str, ...] = ("skull", "head_front")
    solref_time: float = 0.020  # s: time constant (10 timesteps; 10 ms left the launch jumping 0.02–0.09 m)
    solref_damping: float = 1.0  # damping ratio: critically damped, the hit does not bounce off the head
    solimp: tuple[float, float, float] = (0.5, 0.95, 0.01)  # d0, d_width, width (m): soft on first touch
    condim: int = 3  # sliding friction only: a hard head on a hard shell has no rolling or spin friction
    friction: float = 0.2  # sliding: hard plastic on hard plastic (the ball's 0.5 is for the carpet)


def _pairs_xml(f: FieldGeometry, c: HeadBallContact) -> str:
    """``<contact>`` with one ``<pair>`` per head geom of ``c`` and the ball ("" when none)."""
    if not c.geoms:
        return ""
    friction = f"{c.friction:g} {c.friction:g} 0.003 {f.ball_roll_friction:g} {f.ball_roll_friction:g}"
    imp = " ".join(f"{v:g}" for v in c.solimp)
    pairs = "".join(
        f'    <pair name="ball_{g}" geom1="{g}" geom2="ball" condim="{c.condim}" friction="{friction}" '
        f'solref="{c.solref_time:g} {c.solref_damping:g}" solimp="{imp}"/>\n' for g in c.geoms
    )
    return f"\n  <contact>\n{pairs}  </contact>"


PROBES = ("sensor", "python")
SETTLES = ("restore", "simulate")
COASTS = ("ball", "world")
PREFIXES = ("cache", "simulate")


@dataclass(frozen=True)
class SpeedSettings:
    """How ``SoccerWorld`` computes an experiment: each choice has a fast way and the way it was
    done before (``REFERENCE_SPEED``), kept selectable so that
    ``experiments/bench_world.py --compare reference`` measures both in one run (docs/reports/speed.md).

    - ``probe``: the kick's ball-contact probe (``SoccerWorld.probe_ball_contacts``): ``sensor``
      sums MuJoCo contact sensors (one per robot geom, ``robot.BALL_CONTACT_GEOMS``) after each
      physics step; ``python`` walks ``data.contact`` in Python after each step.
    - ``settle``: the 0.2 s stand before the first behavior: ``simulate`` simulates it in every
      experiment (with its servo bias, noise and friction); ``restore`` simulates it once per gait
      from the nominal start and restores that state, moved to each experiment's start pose. Not
      the default: it fails the behavior check (B7's kick travel on S3, −14 % on seeds 0-19 and
      −25 % on seeds 20-39: the lateral kick is sensitive to where B4 leaves the ball, and B4 to
      the stance the bias gives) for 0.2 s of the 7.6 s of a full chain (docs/reports/speed.md).
    - ``coast``: once a kick's ball rolls free of a still robot (``kick_motion.BallWatch``),
      ``ball`` finishes its roll in a model of the field and ball alone; ``world`` keeps stepping
      the whole world until the ball rests.
    - ``prefix``: the phases before a chain's last behavior (the approach and the control, at
      layer 3) are the same for every experiment that runs the same seed with the same
      parameters of their groups (every kick policy of an iteration, with
      ``common_random_numbers=true``). ``cache`` keeps the state they end in (MjData, the
      world's controller state, both generators, the phases' records) per such key and restores
      it, bit for bit the same trace (tests/test_prefix_cache.py); ``simulate`` runs them each
      time.
    """

    probe: str = "sensor"
    settle: str = "simulate"
    coast: str = "ball"
    prefix: str = "cache"

    def __post_init__(self) -> None:
        for key, valid in (("probe", PROBES), ("settle", SETTLES), ("coast", COASTS), ("prefix", PREFIXES)):
            if getattr(self, key) not in valid:
                raise ValueError(f"SpeedSettings.{key}={getattr(self, key)!r} is invalid; valid: {', '.join(valid)}")


#: Every choice as it was before the speed work (2026-12, docs/reports/speed.md).
REFERENCE_SPEED = SpeedSettings(probe="python", settle="simulate", coast="world", prefix="simulate")


@dataclass(frozen=True)
class SceneOptions:
    """Everything that shapes the compiled scene (the model cache is keyed by it)."""

    robot: RobotGeometry = field(default_factory=RobotGeometry)
    field: FieldGeometry = field(default_factory=FieldGeometry)
    timestep: float = 0.002
    impratio: float = 10.0
    tolerance: float = 1e-8  # solver tolerance (MuJoCo's default)
    lines: bool = True  # draw the field lines (visual only)
    head_contact: HeadBallContact = _field(default_factory=HeadBallContact)
    speed: SpeedSettings = _field(default_factory=SpeedSettings)


def scene_xml(opts: SceneOptions = SceneOptions(), robot: bool = True) -> str:
    """The complete MJCF: options, assets, field, goals, ball, robot and its servos (and, with the
    ``sensor`` probe, the ball contact sensors). ``robot=False``: the field and the ball alone,
    without the field lines (the model a free ball coasts in, ``SpeedSettings.coast``)."""
    f = opts.field
    cx, cy = f.center
    floor_half = (f.width / 2 + f.margin + 0.2, f.length / 2 + f.margin + f.goal_depth + 0.2)
    lines = _lines_xml(f) if opts.lines and robot else ""
    body = robot_body_xml(opts.robot) if robot else ""
    actuators = robot_actuator_xml(opts.robot) if robot else ""
    pairs = _pairs_xml(f, opts.head_contact) if robot else ""
    sensors = f"\n  <sensor>\n{robot_ball_sensors_xml()}\n  </sensor>" if robot and opts.speed.probe == "sensor" else ""
    return f"""<mujoco model="pgrc_soccer">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{opts.timestep}" integrator="implicitfast" cone="elliptic" impratio="{opts.impratio}" tolerance="{opts.tolerance}"/>
  <size memory="4M"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="8192"/>
    <map znear="0.01" shadowscale="0.5"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
  </visual>
  <default>{robot_defaults_xml(opts.robot)}
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.1 0.12 0.15" width="256" height="256"/>
    <texture name="carpet" type="2d" builtin="checker" rgb1="0.17 0.5 0.21" rgb2="0.165 0.485 0.205" width="256" height="256"/>
    <material name="carpet" texture="carpet" texrepeat="12 18" reflectance="0.0"/>
    <material name="line" rgba="0.97 0.97 0.97 1"/>
    <material name="goal_opp" rgba="0.95 0.85 0.1 1"/>
    <material name="goal_opp_floor" rgba="0.95 0.85 0.1 0.6"/>
    <material name="goal_own" rgba="0.2 0.6 0.95 1"/>
    <material name="goal_own_floor" rgba="0.2 0.6 0.95 0.6"/>
    <material name="net" rgba="0.9 0.9 0.9 0.35"/>
    <material name="wall" rgba="0.85 0.85 0.85 1"/>
    <material name="ball" rgba="1.0 0.45 0.05 1" specular="0.5"/>{robot_materials_xml()}
  </asset>
  <worldbody>
    <light name="sun" pos="{cx} {cy} 6" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <geom name="floor" type="plane" pos="{cx} {cy} 0" size="{floor_half[0]:.3f} {floor_half[1]:.3f} 0.05" material="carpet" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"/>
{lines}{_goal_xml(f, 'goal_opp', f.goal_center, -1, 'goal_opp')}{_goal_xml(f, 'goal_own', f.own_goal_center, 1, 'goal_own')}{_walls_xml(f)}{_ball_xml(f, (0.5, 0.0))}{body}
    <camera name="overview" pos="{cx + 0.2:.3f} -1.6 1.3" xyaxes="1 0 0 0 0.6 0.8" fovy="45"/>
  </worldbody>{pairs}
  <actuator>
{actuators}
  </actuator>{sensors}
</mujoco>
"""
