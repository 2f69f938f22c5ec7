"""Layer-3 behaviors of the soccer world: the three head kicks (paper §5, B5, B6, B7).

Each plays the ``kick`` group's three keyframes (``pgrc_plugins.soccer.kick_motion``) from the
pose the control behaviors leave — ball under the lowered chin — and each reads the keyframes
its own way: with K the (3, 7) keyframe array of the group (rows k1..k3; columns tilt1, pan,
tilt2, FL_J1, FL_J3, FR_J1, FR_J3), a kick plays K' = P(K) + O, where

- B5 ``head_straight_kick``: P zeroes the pan column (pan held at 0), O = 0. With the searched
  defaults it is a dive: the chest crouches behind the ball (k1), rears up (k2) and drops while the
  neck comes fully down (k3): the head front or skull strikes the ball's back in every kick
  (``BallWatch``'s striker, S1/S4 seeds 0-9 and 100-109) and it rolls 0.7-0.9 m, 4-12° off the goal;
- B6 ``head_spanning_kick``: B5's motion plus its own pan timing (``KickPlayer.head_events``): pan
  to k2 pan + SPAN WINDUP_DELAY after k2 is commanded, then to k3 pan − SWEEP SWEEP_DELAY after k3:
  with the defaults a wind-up left to +30° as the neck dives and a sweep right to −88° through the
  strike. The side of the head adds its push: the ball goes 1.0-1.2 m and 1.24-1.41 m/s against
  B5's 0.7-0.9 m and 1.01-1.21 m/s, 21-26° off the goal (less precise);
- B7 ``lateral_head_kick``: its own schedule on K's k1 legs and hold_1 (LATERAL_PREP,
  LATERAL_HEAD_DEG, LATERAL_SWIPE): a 0.28 s step right-forward turning clockwise (the head ends at
  the ball's right), the head low and turned right, then a pan swipe to +88° (left) with the neck
  fully down: the side of the head pushes the ball to the robot's left, 0.7-0.9 m on S3, the head
  striking in every kick.

So the same Θ_BK serves three kicks, as in the paper; the pan parameters are irrelevant to B5 and
B7, and B7 ignores all of K but k1's legs and hold_1 (PG-RC should find that).

All three are ``KeyframeKick``s, and every kick of this world derives from ``Kick``, the public base
a new kick subclasses (docs/writing-plugins.md): it writes only its motion, ``move(world, t)``, and
``motion_time``; the base watches the ball, ends the kick and reports the ``KickReport`` that f_BK
reads. A kick is done when its motion has played and the ball has come to rest, entered the goal,
or 3 s have passed since its start (``BallWatch.over``), so the ball's whole travel is measured.

No mujoco import here: behaviors talk to the world object they receive.
"""

from __future__ import annotations

import abc
import math

import numpy as np

from pgrc.world import Behavior

from ...soccer.kick_motion import ROLL_LIMIT, BallWatch, KickPlayer, keyframes_from
from ...soccer.reports import KickReport

_D = math.radians
#: B6's pan sweep, on top of B5's motion: the head pans to the k2 pan + SPAN WINDUP_DELAY after k2 is
#: commanded, then sweeps to the k3 pan − SWEEP SWEEP_DELAY after k3 is commanded, through the strike.
#: With the defaults (k2 pan 12°, k3 pan 5°; hold_1 0.46 s, hold_2 0.37 s) the head winds up left to
#: +30° at 0.88 s, as the neck dives, and sweeps right to −88° (the servo's limit) from 0.97 s on:
#: the side of the head adds its push to the dive's. Searched (CMA-ES on B6's head-struck travel and
#: peak speed from the S1/S4 control end states, seeds 0-15).
SPAN = _D(17.58)  # rad
WINDUP_DELAY = 0.418  # s after k2 (hold_1)
SWEEP = _D(105.48)  # rad
SWEEP_DELAY = 0.136  # s after k3 (hold_1 + hold_2)
#: B7's own schedule, on K's k1 leg pose and hold_1: a preparation step (LATERAL_PREP: walk forward
#: 0.26, right 0.84, clockwise 0.30 for 0.28 s with the head low and turned right, pan −23°: the head
#: ends at the ball's right), then LATERAL_SWIPE s after hold_1 the pan swipes left to +88° (the
#: servo's limit, 10.1 rad/s) with the neck fully down and the nose down (tilt1 −68°, tilt2 −15°):
#: the side of the head pushes the ball to the robot's left, where the goal is when the robot has
#: not turned (S3 = B1 B4 B7). B7 reads only k1's legs and hold_1 of Θ_BK. Searched (CMA-ES on B7's
#: head-struck f_BK from the S3 control end states, seeds 0-15, with the kick defaults above).
LATERAL_HEAD_DEG = {"start": (-66.48, -23.21, 27.94), "swipe": (-68.01, 88.0, -14.99)}
LATERAL_PREP = (0.2557, -0.842, -0.3029, 0.2772)  # walk (vx, vy, w) and its duration (s)
LATERAL_SWIPE = 0.0019  # s after hold_1


class Kick(Behavior):
    """Base of a soccer-world kick: a subclass writes its motion, the base reports the ball.

    Implement ``move(world, t)``, called every control tick (8 ms) with t the seconds since the
    kick started, to command the robot (``world.set_head``, ``world.set_joint_targets``,
    ``world.walk``, ``world.stand``); set ``motion_time`` (s, class attribute, or in ``start``
    from the parameters) to how long the motion lasts. Override ``start`` to read your groups
    (call ``super().start(world, params, rng)`` first: it keeps ``self.params``, starts the ball's
    watch and makes the robot stand).

    The kick phase ends at the first of: the ball entered the goal; ``motion_time`` + ``SETTLE``
    (0.3 s) have passed and the ball rolls slower than ``REST_SPEED`` (0.05 m/s); ``ROLL_LIMIT``
    (3 s) since the start (``BallWatch.over``); the fall of the robot; ``timeout`` (3.5 s, a
    backstop). Then ``measurements`` reports the ``KickReport`` (the ball's travel, progress toward
    the goal, direction error, goal, head strike) and the watch's other figures (striker, peak
    speed, ``summary``). A motion longer than about 2.7 s is cut by ``ROLL_LIMIT``.
    """

    role = "kick"
    world = "soccer"
    timeout = ROLL_LIMIT + 0.5  # s: BallWatch ends every kick by ROLL_LIMIT
    motion_time: float = 1.0  # s the motion lasts; the kick then waits for the ball

    def start(self, world, params, rng: np.random.Generator) -> None:
        super().start(world, params, rng)
        self.watch = BallWatch(start=world.ball_position(), t0=world.time)
        world.stand()

    @abc.abstractmethod
    def move(self, world, t: float) -> None:
        """Command the robot at t seconds after the kick's start (every control tick)."""

    def act(self, world, rng: np.random.Generator) -> None:
        self.move(world, world.time - self.watch.t0)
        self.watch.update(world)

    def done(self, world) -> bool:
        return self.watch.over(world, self.motion_time)

    def report(self, world) -> KickReport:
        """The ball's displacement since the kick's start, as f_BK reads it."""
        return KickReport.from_data(self.watch.summary(world), self.name)

    def measurements(self, world) -> dict:
        """``BallWatch.summary``: the ``KickReport`` keys, the striker, the ball's peak speed, and
        the experiment's ``summary`` (goal, ball_travel, ball_progress, angle_error_deg, ...)."""
        return self.watch.summary(world)


class KeyframeKick(Kick):
    """Plays ``plan(K)`` of the ``kick`` group (Θ_BK) with the group's hold times (B5, B6, B7)."""

    groups = ("kick",)

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        """The keyframes this kick plays, from the group's (3, 7) array."""
        return keyframes

    def head_events(self, keyframes: np.ndarray, hold_1: float, hold_2: float) -> tuple:
        """Head commands ((t, tilt1, pan, tilt2), ...; None keeps the keyframe's) from t on (none by default)."""
        return ()

    #: optional preparation before the keyframes: (vx, vy, w, seconds, tilt1, pan, tilt2) — walk with
    #: the omnidirectional command for ``seconds`` holding the head pose (deg), then stand and play the
    #: keyframes (their times shifted by ``seconds``). None: no preparation.
    prep: tuple | None = None

    def start(self, world, params, rng: np.random.Generator) -> None:
        super().start(world, params, rng)
        kick = params["kick"]
        keyframes, h1, h2 = keyframes_from(kick), float(kick["hold_1"]), float(kick["hold_2"])
        self.prep_time = float(self.prep[3]) if self.prep else 0.0
        self._prep_head = tuple(_D(v) for v in self.prep[4:]) if self.prep else ()  # rad
        self.player = KickPlayer(self.plan(keyframes), h1, h2, head_events=self.head_events(keyframes, h1, h2))
        self.motion_time = self.prep_time + self.player.duration

    def move(self, world, t: float) -> None:
        if t < self.prep_time:
            vx, vy, w = self.prep[:3]
            world.walk(vx, vy, w)
            world.set_head(*self._prep_head)
        else:
            if self.prep_time and self.player.stage < 0:
                world.stand()
            self.player.update(world, t - self.prep_time)


class HeadStraightKick(KeyframeKick):
    """B5: dive on the ball and hit it with the head, the pan held at 0 (K' = K with pan = 0)."""

    name = "head_straight_kick"
    doc = "B5: dive and hit the ball with the head, pan at 0"

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        out = keyframes.copy()
        out[:, 1] = 0.0
        return out


class HeadSpanningKick(KeyframeKick):
    """B6: B5's dive with a pan sweep: wind-up left to k2 pan + SPAN during the dive, sweep right to
    k3 pan − SWEEP through the strike (K's pan column gives the sweep's amplitude)."""

    name = "head_spanning_kick"
    doc = "B6: dive with a pan sweep: stronger, less precise"

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        out = keyframes.copy()
        out[:, 1] = 0.0  # the pan follows head_events from the wind-up on
        return out

    def head_events(self, keyframes, hold_1, hold_2):
        return (
            (hold_1 + WINDUP_DELAY, None, float(keyframes[1, 1]) + SPAN, None),
            (hold_1 + hold_2 + SWEEP_DELAY, None, float(keyframes[2, 1]) - SWEEP, None),
        )


class LateralHeadKick(KeyframeKick):
    """B7: step to the ball's right, then hit it sideways (to the robot's left) with a pan swipe to +88°."""

    name = "lateral_head_kick"
    doc = "B7: hit the ball laterally with a pan sweep"
    prep = (*LATERAL_PREP, *LATERAL_HEAD_DEG["start"])

    def plan(self, keyframes: np.ndarray) -> np.ndarray:
        out = keyframes.copy()
        out[:, 3:] = keyframes[0, 3:]  # the legs hold k1's pose (knees folded, feet forward)
        return out

    def head_events(self, keyframes, hold_1, hold_2):
        rad = lambda key: tuple(_D(v) for v in LATERAL_HEAD_DEG[key])  # noqa: E731
        return ((0.0, *rad("start")), (hold_1 + LATERAL_SWIPE, *rad("swipe")))
