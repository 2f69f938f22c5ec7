"""Layer-2 behaviors of the soccer world: the two ball controls (paper §5, B3 and B4).

Both read the ``control`` group (``pgrc_plugins.soccer.groups_attack``: slow-down distance d_s,
rotation gain k_ω, turn rate ω_max, chin tilt) and walk with the ``gait`` group (learned at layer
1, before them). Both keep the ball at the *trap point* (robot frame (TRAP_X, 0), under the
lowered chin) with a translation ∝ the ball's offset from it:

    v_x = clip((b_x − TRAP_X)/d_s),  v_y = clip(b_y/d_s)            (walk command units)

and both leave the ball there with the head down, the pose every kick starts from. They differ
in the rotation and in when they are done (see the classes). Each reports the chin gap statistics
of ``PossessionMonitor`` in ``Phase.data`` (``chin_gap_mean``, ``chin_gap_max``, ``ball_lost``),
counted from the moment the chin is down (HEAD_DOWN_TIME after it was commanded).

No mujoco import here: behaviors talk to the world object they receive.
"""

from __future__ import annotations

import math

import numpy as np

from pgrc.world import Behavior

from ...soccer.ballcontrol import CHIN_TILT2, CONTROLLED_GAP, TRAP_X, PossessionMonitor, ball_speed, chin_gap, clip

HEAD_DOWN_TIME = 0.4  # s: the neck needs ~0.35 s at 3.2 rad/s to bring the chin down
PIVOT_RATIO = 2.0  # v_y per unit ω command that makes the robot turn about the trap point
HEADING_TOLERANCE = 0.15  # rad: B3 is done when facing the goal within this
TRAP_TOLERANCE = 0.03  # m: ball offset from the trap point accepted at the end
BEARING_TOLERANCE = 0.12  # rad: B4 is done when the ball is this straight ahead
STILL_SPEED = 0.08  # m/s: B4 leaves a ball slower than this


class _Control(Behavior):
    """What both controls share: parameters, the trap-point translation, the possession monitor."""

    role = "control"
    groups = ("gait", "control")
    world = "soccer"
    timeout = 4.0

    def start(self, world, params, rng: np.random.Generator) -> None:
        super().start(world, params, rng)
        c = params["control"]
        self.slow_distance = float(c["slow_distance"])
        self.rotation_gain = float(c["rotation_gain"])
        self.turn_rate = float(c["turn_rate"])
        self.chin_tilt = float(c["chin_tilt"])
        self.t0 = world.time
        self.monitor = PossessionMonitor()
        world.release_joints()

    def trap_translation(self, bx: float, by: float) -> tuple[float, float]:
        """(v_x, v_y) = clip((b_x − TRAP_X, b_y)/d_s): slows ∝ the ball's offset from the trap point."""
        return clip((bx - TRAP_X) / self.slow_distance), clip(by / self.slow_distance)

    def lower_chin(self, world) -> None:
        world.set_head(self.chin_tilt, 0.0, CHIN_TILT2)

    def at_trap(self, world) -> bool:
        bx, by = world.ball_in_robot()
        return abs(bx - TRAP_X) <= TRAP_TOLERANCE and abs(by) <= TRAP_TOLERANCE

    def measurements(self, world) -> dict:
        out = self.monitor.summary(world)
        out["control_time"] = world.time - self.t0
        return out


class RotationalCarry(_Control):
    """B3: trap the ball under the chin, then turn toward the goal with it.

    The chin comes down (tilt1 = chin tilt, tilt2 = 40°) while the robot creeps to the trap point;
    after HEAD_DOWN_TIME it turns about the ball: with ψ the heading error toward the goal (ball →
    goal direction minus heading),

        ω = clip(k_ω·ψ, ±ω_max),  v_y = −2·ω + clip(b_y/d_s),  v_x = clip((b_x − TRAP_X)/d_s),

    the −2·ω lateral step keeping the pivot at the trap point (a turn about a point d ahead moves
    the trunk sideways at −ω·d). Done when |ψ| ≤ 0.15 rad with the ball at the trap point and the
    chin gap ≤ 4 cm; times out after 4 s.
    """

    name = "rotational_carry"
    doc = "B3: trap the ball under the chin and turn toward the goal with it"

    def act(self, world, rng: np.random.Generator) -> None:
        self.lower_chin(world)
        bx, by = world.ball_in_robot()
        vx, vy = self.trap_translation(bx, by)
        if world.time - self.t0 < HEAD_DOWN_TIME:
            world.walk(vx, vy, 0.0)
            return
        self.monitor.add(world)
        w = clip(self.rotation_gain * world.heading_error_to_goal(), self.turn_rate)
        world.walk(vx, vy - PIVOT_RATIO * w, w)

    def done(self, world) -> bool:
        if world.time - self.t0 < HEAD_DOWN_TIME:
            return False
        return (
            abs(world.heading_error_to_goal()) <= HEADING_TOLERANCE
            and self.at_trap(world)
            and chin_gap(world) <= CONTROLLED_GAP
        )


class GradualReach(_Control):
    """B4: reach the ball gently — translation ∝ ball distance, rotation ∝ robot–ball angle.

    With the ball at (b_x, b_y) in the robot frame and β = atan2(b_y, b_x) its bearing,

        v_x = clip((b_x − TRAP_X)/d_s),  v_y = clip(b_y/d_s),  ω = clip(k_ω·β, ±ω_max),

    so both slow down as the ball comes to the trap point straight ahead; the chin comes down once
    the ball is within d_s of it. The robot keeps the heading the approach gave it (B2 faces the
    goal, B1 faces the ball with the goal to its left — the lateral kick's case). Done when the
    ball is at the trap point, within 0.12 rad of straight ahead, slower than 0.08 m/s, and the
    head has been down for HEAD_DOWN_TIME; times out after 4 s.
    """

    name = "gradual_reach"
    doc = "B4: slow down ∝ ball distance and angle, reach the ball without knocking it"

    def start(self, world, params, rng: np.random.Generator) -> None:
        super().start(world, params, rng)
        self.chin_since: float | None = None

    def act(self, world, rng: np.random.Generator) -> None:
        bx, by = world.ball_in_robot()
        vx, vy = self.trap_translation(bx, by)
        w = clip(self.rotation_gain * math.atan2(by, bx), self.turn_rate)
        world.walk(vx, vy, w)
        if self.chin_since is None and math.hypot(bx - TRAP_X, by) <= self.slow_distance:
            self.chin_since = world.time
        if self.chin_since is not None:
            self.lower_chin(world)
            if world.time - self.chin_since >= HEAD_DOWN_TIME:
                self.monitor.add(world)

    def done(self, world) -> bool:
        if self.chin_since is None or world.time - self.chin_since < HEAD_DOWN_TIME:
            return False
        bx, by = world.ball_in_robot()
        return self.at_trap(world) and abs(math.atan2(by, bx)) <= BEARING_TOLERANCE and ball_speed(world) < STILL_SPEED
