"""Layer-3 behaviors of the soccer world: the three head kicks (paper §5, B5, B6, B7).

Each plays the ``kick`` group's three keyframes (``pgrc_plugins.soccer.kick_motion``) from the
pose the control behaviors leave — ball under the lowered chin — and each reads the keyframes
its own way: with K the (3, 7) keyframe array of the group (rows k1..k3; columns tilt1, pan,
tilt2, FL_J1, FL_J3, FR_J1, FR_J3), a kick plays K' = P(K) + O, where

- B5 ``head_straight_kick``: P zeroes the pan column (pan held at 0), O = 0;
- B6 ``head_spanning_kick``: P = identity, O sweeps the pan from −SPAN to +SPAN around the
  keyframes' pan (k1 − SPAN, k2 and k3 + SPAN, SPAN = 20°): the head swings across as it dives;
- B7 ``lateral_head_kick``: P zeroes the pan column, O swipes the pan to +88° (left) at k2 and k3
  (LATERAL_OFFSET), pushing the ball toward the robot's left, where the goal is when the robot has
  not turned (S3 = B1 B4 B7).

So the same Θ_BK serves three kicks, as in the paper, and the pan parameters are irrelevant to
B5 and B7 by construction (PG-RC should find that). A kick is done when the keyframes have played and
the ball has come to rest, entered the goal, or 3 s have passed (``BallWatch``), so the ball's
travel is measured; the kick's measurements go to ``Phase.data``.

No mujoco import here: behaviors talk to the world object they receive.
"""

from __future__ import annotations

import math

import numpy as np

from pgrc.world import Behavior

from ..soccer.kick_motion import BallWatch, KickPlayer, keyframes_from

_D = math.radians
SPAN = _D(20.0)  # B6's pan sweep amplitude (rad)
SPAN_OFFSET = np.array([[0.0, -SPAN, 0, 0, 0, 0, 0], [0.0, SPAN, 0, 0, 0, 0, 0], [0.0, SPAN, 0, 0, 0, 0, 0]])
#: B7's fixed offsets (rad): with the keyframes' pan zeroed, the head stays straight at k1 and swipes
#: to the left (pan +88°, the servo's limit, at 10.1 rad/s) at k2 and k3: the ball goes to the robot's
#: left, where the goal is when the robot has not turned (S3 = B1 B4 B7).
LATERAL_OFFSET = np.array([[0.0, 0.0, 0, 0, 0, 0, 0], [0.0, _D(88.0), 0, 0, 0, 0, 0], [0.0, _D(88.0), 0, 0, 0, 0, 0]])


class _HeadKick(Behavior):
    """Plays ``plan(K)`` with the group's hold times and watches the ball until the kick is over."""

    role = "kick"
    groups = ("kick",)
    world = "soccer"
    timeout = 3.5  # s: BallWatch ends every kick by 3 s

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        """The keyframes this kick plays, from the group's (3, 7) array."""
        return keyframes

    def start(self, world, params, rng: np.random.Generator) -> None:
        super().start(world, params, rng)
        kick = params["kick"]
        self.player = KickPlayer(self.plan(keyframes_from(kick)), float(kick["hold_1"]), float(kick["hold_2"]))
        self.watch = BallWatch(start=world.ball_position(), t0=world.time)
        world.stand()

    def act(self, world, rng: np.random.Generator) -> None:
        self.player.update(world, world.time - self.watch.t0)
        self.watch.update(world)

    def done(self, world) -> bool:
        return self.watch.over(world, self.player.duration)

    def measurements(self, world) -> dict:
        return self.watch.summary(world)


class HeadStraightKick(_HeadKick):
    """B5: dive on the ball and hit it with the head, the pan held at 0 (K' = K with pan = 0)."""

    name = "head_straight_kick"
    doc = "B5: dive and hit the ball with the head, pan at 0"

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        out = keyframes.copy()
        out[:, 1] = 0.0
        return out


class HeadSpanningKick(_HeadKick):
    """B6: dive with a pan sweep, K' = K + SPAN_OFFSET (pan −20° → +20° around K's pan)."""

    name = "head_spanning_kick"
    doc = "B6: dive with a pan sweep: stronger, less precise"

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        return keyframes + SPAN_OFFSET


class LateralHeadKick(_HeadKick):
    """B7: hit the ball sideways (to the robot's left) with the pan, K' = K with pan = 0, + LATERAL_OFFSET."""

    name = "lateral_head_kick"
    doc = "B7: hit the ball laterally with a pan sweep"

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        out = keyframes.copy()
        out[:, 1] = 0.0
        return out + LATERAL_OFFSET
