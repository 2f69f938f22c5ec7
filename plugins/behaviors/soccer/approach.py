"""Layer-1 behaviors of the soccer world: the two ball approaches (paper §5, B1 and B2).

Both walk with the trot of ``pgrc_plugins.soccer.gait`` (they declare the ``gait`` group: the
scenario configures the walking engine from it) and end when the ball sits in the *ready window*
just in front of the chin (``SoccerWorld.ball_ready``: robot-frame x within 0.20 ± 0.04 m,
|y| ≤ 0.03 m). Their steering laws are fixed; what learning changes is how the robot walks.

No mujoco import here: behaviors talk to the world object they receive.
"""

from __future__ import annotations

import math

import numpy as np

from pgrc.world import Behavior

SLOW_RADIUS = 0.12  # m: inside it the translation command falls off linearly to the target
TURN_GAIN = 2.0  # ω command per rad of heading error
ALIGN_TOLERANCE = 0.35  # rad: B2 is done only when facing the goal within this
DETOUR = 0.25  # m: B2's extra back-off when the robot is beside the ball, see its act()
ALIGN_RADIUS = 0.4  # m: B2 faces its target point beyond this distance, the goal at 0


_atan2, _cos, _sin, _hypot = math.atan2, math.cos, math.sin, math.hypot


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def _clip(v: float, lo: float = -1.0, hi: float = 1.0) -> float:
    return lo if v < lo else hi if v > hi else v


def translation_command(ex: float, ey: float) -> tuple[float, float]:
    """(v_x, v_y) toward a robot-frame error (ex, ey): unit direction × min(1, |e|/SLOW_RADIUS)."""
    dist = math.hypot(ex, ey)
    if dist < 1e-6:
        return 0.0, 0.0
    gain = min(1.0, dist / SLOW_RADIUS)
    return gain * ex / dist, gain * ey / dist


def look_at_ball(world, bx: float, by: float) -> None:
    """Pan the head toward the ball (tilt fixed), as an AIBO tracks it."""
    world.set_head(0.0, _clip(math.atan2(by, bx), -1.2, 1.2), 0.0)


class FastApproach(Behavior):
    """B1: shortest omnidirectional path to the ball.

    With the ball at (b_x, b_y) in the robot frame, the target is the ready point; the walk
    command is the unit translation toward e = (b_x − 0.20, b_y), scaled by min(1, |e|/0.12),
    while turning to face the ball: ω = clip(2·atan2(b_y, b_x)).
    """

    name = "fast_approach"
    role = "approach"
    groups = ("gait",)
    world = "soccer"
    timeout = 10.0
    doc = "B1: omnidirectional shortest path to the ball"

    def act(self, world, rng: np.random.Generator) -> None:
        bx, by = world.ball_in_robot()
        vx, vy = translation_command(bx - world.ready_x, by)
        bearing = _atan2(by, bx)
        w = TURN_GAIN * bearing
        world.walk(vx, vy, -1.0 if w < -1.0 else 1.0 if w > 1.0 else w)
        world.set_head(0.0, -1.2 if bearing < -1.2 else 1.2 if bearing > 1.2 else bearing, 0.0)  # look_at_ball

    def done(self, world) -> bool:
        return world.ball_ready()


class AligningApproach(Behavior):
    """B2: approach the ball while the heading turns toward the opponent goal.

    With u the unit vector from the ball to the goal center and γ the angle between u and the
    robot→ball direction, the robot walks to P = ball − u·(0.20 + 0.25·(1 − cos γ)/2) (directly
    behind the ball as seen from the goal, backed off while it is still beside the ball, so it
    circles instead of pushing it). Its heading turns from facing P, ψ_P, to facing the goal,
    ψ_u, as P nears: ψ* = ψ_P + α·wrap(ψ_u − ψ_P), α = clip(1 − |P − robot|/0.4, 0, 1),
    ω = clip(2·wrap(ψ* − ψ)). Done when the ball is ready and |ψ_u − ψ| ≤ 0.35 rad.
    """

    name = "aligning_approach"
    role = "approach"
    groups = ("gait",)
    world = "soccer"
    timeout = 10.0
    doc = "B2: approach while turning toward the opponent goal"

    def act(self, world, rng: np.random.Generator) -> None:
        # translation_command, _wrap, _clip, look_at_ball and world.to_robot inlined (the same
        # float operations in the same order: this runs every tick)
        b0, b1 = world.ball_xy()
        rx, ry, heading = world.robot_pose()
        goal_dir = world.goal_heading()
        ux, uy = _cos(goal_dir), _sin(goal_dir)
        to_ball = _atan2(b1 - ry, b0 - rx)
        back_off = world.ready_x + DETOUR * (1.0 - _cos(to_ball - goal_dir)) / 2.0
        px, py = b0 - ux * back_off, b1 - uy * back_off
        c, s = world.heading_cos_sin()
        dx, dy = px - rx, py - ry
        ex, ey = c * dx + s * dy, -s * dx + c * dy
        dist = _hypot(ex, ey)
        if dist < 1e-6:
            vx = vy = 0.0
        else:
            gain = dist / SLOW_RADIUS
            if not gain < 1.0:
                gain = 1.0
            vx, vy = gain * ex / dist, gain * ey / dist
        blend = 1.0 - dist / ALIGN_RADIUS
        blend = blend if blend > 0.0 else 0.0
        blend = blend if blend < 1.0 else 1.0
        to_target = _atan2(dy, dx)
        a = goal_dir - to_target
        wanted = to_target + blend * _atan2(_sin(a), _cos(a))
        a = wanted - heading
        w = TURN_GAIN * _atan2(_sin(a), _cos(a))
        world.walk(vx, vy, -1.0 if w < -1.0 else 1.0 if w > 1.0 else w)
        bx, by = world.ball_in_robot()
        pan = _atan2(by, bx)
        world.set_head(0.0, -1.2 if pan < -1.2 else 1.2 if pan > 1.2 else pan, 0.0)

    def done(self, world) -> bool:
        return world.ball_ready() and abs(world.heading_error_to_goal()) <= ALIGN_TOLERANCE
