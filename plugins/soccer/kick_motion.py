"""A keyframe kick player and the ball's watch during a kick, on a ``SoccerWorld``.

No mujoco import. A kick is three keyframes of the 7 kick joints (``groups_attack.KICK_JOINTS``:
tilt1, pan, tilt2, FL_J1, FL_J3, FR_J1, FR_J3) and two hold times: keyframe 1 is commanded at
t = 0, keyframe 2 at t = hold_1, keyframe 3 at t = hold_1 + hold_2 and held to the end. The world's
servos move toward each target at their speed limits (J1 4.9, J3 5.3, tilt1 3.2, pan 10.1,
tilt2 5.8 rad/s), so a keyframe held shorter than its travel time is never reached: that is
the kick's speed. The back legs (and the front J2) hold the gait's stance.

``BallWatch`` follows the ball from the kick's start: its peak speed, whether it entered the
goal, and which robot geom struck it (the *striker*, below), and tells when the kick is over — the keyframes played, then ``SETTLE`` seconds, then the
ball slower than ``REST_SPEED`` or in the goal, or ``ROLL_LIMIT`` seconds after the start.

*Striker*: a watch turns on the world's ball-contact probe (``SoccerWorld.probe_ball_contacts``) at
its first update:
after every physics step it sums the impulse each robot geom gives the ball. Every control tick,
the change Δv of the ball's horizontal velocity (m/s; ticks with |Δv| < ``JITTER_DV`` are skipped)
is credited to the robot geoms whose impulse pushed the ball along it (impulse · Δv/|Δv| > 0), in
proportion to that push, and at most the Δv those pushes account for (Σ push / ball mass): a
bounce on the floor or a post credits nobody, a chin pressing a resting ball down credits nothing
(no horizontal change), and a leg strike shorter than a tick is credited to the leg even when it
has left the ball by the tick's end. The striker is the geom that pushed most in the tick of the
kick's hardest hit (the largest Δv credited to the robot). ``HEAD_GEOMS`` (neck, skull,
head_front, chin) count as a head strike. ``first_contact`` is the top pusher of the first tick
whose credited Δv exceeds ``HIT_DV``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ballcontrol import ball_speed, in_goal
from .groups_attack import KICK_JOINTS

SETTLE = 0.3  # s after keyframe 3 is commanded before the ball may be judged at rest
REST_SPEED = 0.05  # m/s
ROLL_LIMIT = 3.0  # s after the kick's start: the kick is over whatever the ball does
CONTROL_DT = 0.008  # s: the world's control tick (``world.CONTROL_DT``; no mujoco import here)

HEAD_INDEX = (0, 1, 2)  # tilt1, pan, tilt2 in a keyframe row
LEG_JOINTS = tuple(joint for _, joint in KICK_JOINTS[3:])
HEAD_GEOMS = frozenset({"neck", "skull", "head_front", "chin"})  # a strike by one of them is a head strike
JITTER_DV = 0.02  # m/s: a tick's |Δv| below it is resting-contact jitter (a held ball), credited to nobody
HIT_DV = 0.05  # m/s: a tick's |Δv| from which a contact counts as a hit (first_contact)
#: below this |Δv|², |Δv| (np.hypot, within an ulp) is surely below JITTER_DV: no hypot needed
_SURELY_JITTER2 = 0.99 * JITTER_DV * JITTER_DV


def keyframes_from(kick: dict[str, float]) -> np.ndarray:
    """The (3, 7) keyframe array (rad) from the ``kick`` group's ``k{1,2,3}_{joint}`` values."""
    return np.array([[float(kick[f"k{k}_{suffix}"]) for suffix, _ in KICK_JOINTS] for k in (1, 2, 3)])


@dataclass
class KickPlayer:
    """Commands keyframe k when its time comes: k1 at 0, k2 at hold_1, k3 at hold_1 + hold_2."""

    keyframes: np.ndarray  # (3, 7) rad
    hold_1: float
    hold_2: float
    #: optional head schedule ((t, tilt1, pan, tilt2), ...), t (s) after the kick's start, increasing:
    #: from an event's t on, its non-None angles replace the keyframes' head columns (None: keep the
    #: keyframe's). The kicks' own timing (B6's pan sweep, B7's lateral swipe).
    head_events: tuple[tuple[float, float | None, float | None, float | None], ...] = ()
    stage: int = -1
    event: int = -1
    #: [since, until): the elapsed times at which stage and event are those commanded last
    _since: float = math.inf
    _until: float = -math.inf

    @property
    def duration(self) -> float:
        """Time at which the last keyframe is commanded (s)."""
        return self.hold_1 + self.hold_2

    def stage_at(self, elapsed: float) -> int:
        return 0 if elapsed < self.hold_1 else 1 if elapsed < self.hold_1 + self.hold_2 else 2

    def event_at(self, elapsed: float) -> int:
        """Index of the last head event due at ``elapsed`` (−1 before the first)."""
        i = -1
        for j, event in enumerate(self.head_events):
            if elapsed >= event[0]:
                i = j
        return i

    def update(self, world, elapsed: float) -> None:
        """Command the keyframe (and head event) of ``elapsed`` if not the one already commanded."""
        if self._since <= elapsed < self._until:  # no keyframe or event time in between: nothing new
            return
        k, e = self.stage_at(elapsed), self.event_at(elapsed)
        times = (self.hold_1, self.hold_1 + self.hold_2, *(event[0] for event in self.head_events))
        self._since = max((t for t in times if t <= elapsed), default=-math.inf)
        self._until = min((t for t in times if t > elapsed), default=math.inf)
        if k == self.stage and e == self.event:
            return
        legs = k != self.stage
        self.stage, self.event = k, e
        row = self.keyframes[k]
        head = [float(row[i]) for i in HEAD_INDEX]
        if e >= 0:
            head = [h if v is None else float(v) for h, v in zip(head, self.head_events[e][1:])]
        world.set_head(*head)
        if legs:
            world.set_joint_targets({joint: float(q) for joint, q in zip(LEG_JOINTS, row[3:])})


@dataclass
class BallWatch:
    """The ball during a kick: start position, peak speed, goal; when the kick is over."""

    start: np.ndarray  # ball (x, y, z) at the kick's start
    t0: float
    peak_speed: float = 0.0
    goal: bool = False
    goal_time: float | None = None
    impulse: dict = None  # geom name -> Σ|Δv| credited (m/s)
    first_contact: str = ""
    hardest: tuple = (0.0, "")  # (Δv the robot gave, m/s; the geom that pushed most) of the hardest-hit tick
    launch_speed: float = 0.0  # m/s: the ball's horizontal speed after the last tick the robot pushed it
    head_gap: float = math.inf  # m: the closest the skull or head front came to the ball (0: it touched)
    _v: tuple = None  # the ball's (v_x, v_y) at the last update
    _mass: float = 0.0

    def update(self, world) -> None:
        s = world.ball_speed()
        if s > self.peak_speed:
            self.peak_speed = s
        if not self.goal and world.ball_in_goal():
            self.goal, self.goal_time = True, world.time - self.t0
        if self.head_gap > 0.0:
            self.head_gap = min(self.head_gap, world.head_ball_gap())
        self._credit(world)

    def _credit(self, world) -> None:
        """Credit this tick's change of the ball's horizontal velocity to the robot geoms that
        pushed the ball along it (see the module doc)."""
        if self.impulse is None:  # the first update, before the kick's first tick
            self.impulse, self._mass = {}, float(world.model.body_mass[world.ball_id])
            if not world.probing_ball:
                world.probe_ball_contacts()
        v = world.ball_velocity_xy()  # (v_x, v_y) floats: the same differences as numpy's
        prev, self._v = self._v, v
        if prev is None:
            return
        d0, d1 = v[0] - prev[0], v[1] - prev[1]
        if d0 * d0 + d1 * d1 < _SURELY_JITTER2:  # most ticks: a held or rolling ball
            return
        size = float(np.hypot(d0, d1))
        if size < JITTER_DV:
            return
        unit = np.array((d0, d1)) / size
        push = {g: float(j[:2] @ unit) for g, j in world.ball_impulse.items()}
        push = {g: p for g, p in push.items() if p > 0.0}
        total = sum(push.values())
        if total <= 0.0:
            return  # the floor, a post, a bounce: nobody of the robot
        given = min(size, total / self._mass)  # the part of Δv the robot's pushes account for
        for g, p in push.items():
            self.impulse[g] = self.impulse.get(g, 0.0) + given * p / total
        top = max(push, key=push.get)
        self.launch_speed = math.hypot(*v)
        if given > self.hardest[0]:
            self.hardest = (given, top)
        if not self.first_contact and given > HIT_DV:
            self.first_contact = top

    @property
    def striker(self) -> str:
        """The robot geom of the kick's hardest hit on the ball ("" if the robot never hit it)."""
        return self.hardest[1]

    def over(self, world, motion_duration: float) -> bool:
        elapsed = world.time - self.t0
        if self.goal or elapsed >= ROLL_LIMIT:
            return True
        if elapsed < motion_duration + SETTLE:
            return False
        if world.ball_speed() < REST_SPEED:
            return True
        if getattr(world, "speed", None) is not None and world.speed.coast == "ball" and world.ball_is_free():
            self._coast(world, motion_duration)
            return True
        return False

    def _coast(self, world, motion_duration: float) -> None:
        """The rest of the kick with the ball rolling free of the robot (``SoccerWorld.coast_ball``):
        tick for tick what ``update`` and ``over`` would do, on the ball alone."""
        self._observe_ball(world, *world.ball_position()[:2], ball_speed(world), world.time)
        t0, rest_from = self.t0, motion_duration + SETTLE

        def after_tick(t: float, pos, vel) -> bool:
            v0, v1, _ = vel.tolist()
            speed = math.hypot(v0, v1)
            elapsed = t - t0
            if self.goal or elapsed >= ROLL_LIMIT or (elapsed >= rest_from and speed < REST_SPEED):
                return True  # over(), at the start of the next tick
            x, y, _ = pos.tolist()
            self._observe_ball(world, x, y, speed, t)  # update(), before it
            return False

        world.coast_ball(after_tick, max_ticks=int(math.ceil((t0 + ROLL_LIMIT - world.time) / CONTROL_DT)) + 1)
        self._v = world.ball_velocity_xy()

    def _observe_ball(self, world, x: float, y: float, speed: float, t: float) -> None:
        """``update``'s peak speed and goal for a ball at (x, y) rolling at ``speed`` at time t."""
        if speed > self.peak_speed:
            self.peak_speed = speed
        if not self.goal and in_goal(world, x, y):
            self.goal, self.goal_time = True, t - self.t0

    def summary(self, world) -> dict:
        """JSON scalars for ``Phase.data``: the ball's start, end, travel, direction and goal."""
        end = world.ball_position()
        dx, dy = float(end[0] - self.start[0]), float(end[1] - self.start[1])
        gx, gy = world.goal_center
        to_goal = math.atan2(gy - self.start[1], gx - self.start[0])
        travel = math.hypot(dx, dy)
        direction = math.atan2(dy, dx) if travel > 1e-6 else to_goal + math.pi
        err = (direction - to_goal + math.pi) % (2 * math.pi) - math.pi
        return {
            "kick_ball_start": [float(v) for v in self.start[:2]],
            "kick_ball_end": [float(v) for v in end[:2]],
            "kick_travel": travel,
            "kick_progress": dx * math.cos(to_goal) + dy * math.sin(to_goal),
            "kick_goal_distance": math.hypot(gx - self.start[0], gy - self.start[1]),
            "kick_angle_error": abs(err),
            "kick_peak_speed": self.peak_speed,
            "kick_launch_speed": self.launch_speed,
            "kick_head_gap": self.head_gap if math.isfinite(self.head_gap) else 0.3,
            "kick_end_speed": ball_speed(world),
            "goal": self.goal,
            "striker": self.striker,
            "head_strike": self.striker in HEAD_GEOMS,
            "first_contact": self.first_contact,
            "striker_dv": self.hardest[0],
            "kick_impulse": {k: round(v, 4) for k, v in sorted((self.impulse or {}).items())},
            # copied into the experiment's summary (scenario.summary → results.json)
            "summary": {
                "goal": self.goal,
                "ball_travel": round(travel, 4),
                "ball_progress": round(dx * math.cos(to_goal) + dy * math.sin(to_goal), 4),
                "angle_error_deg": round(math.degrees(abs(err)), 2),
                "peak_speed": round(self.peak_speed, 4),
                "striker": self.striker,
                "head_strike": self.striker in HEAD_GEOMS,
            },
        }
