"""Ball-possession and goal queries on a ``SoccerWorld``, for the control and kick behaviors.

No mujoco import: everything reads the world's public accessors and its MjData arrays (``data``,
``ball_id``, ``chin_site``). All positions are in the field frame of ``pgrc_plugins.soccer.field``.

- *Trap point*: where a controlled ball sits, robot frame x = ``TRAP_X`` ahead of the trunk
  center, y = 0 — under the lowered chin, just ahead of the front paws.
- *Chin gap*: g = max(0, |c − b| − r), c the chin-tip site, b the ball center, r its radius: 0 when
  the chin touches the ball.
- *Goal*: the ball center past the opponent goal line (y > y_goal) with |x − x_goal| < w/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TRAP_X = 0.205  # m: ball center ahead of the trunk center when held under the chin
CHIN_TILT2 = math.radians(40.0)  # head tilt2 while trapping: chin tip forward, over the ball's front
CONTROLLED_GAP = 0.04  # m: chin gap up to which the ball counts as controlled
LOST_GAP = 0.10  # m: chin gap beyond which the ball counts as lost


def chin_gap(world) -> float:
    """g = max(0, |chin tip − ball center| − r) (m) (``SoccerWorld.chin_gap``)."""
    return world.chin_gap()


def ball_speed(world) -> float:
    """|v_xy| of the ball (m/s) (``SoccerWorld.ball_speed``)."""
    return world.ball_speed()


def in_goal(world, x: float, y: float) -> bool:
    """True when (x, y) is past the opponent goal line, between the posts."""
    f = world.options.field
    gx, gy = f.goal_center
    return y > gy and abs(x - gx) < f.goal_width / 2


def ball_in_goal(world) -> bool:
    """``in_goal`` of the ball center (``SoccerWorld.ball_in_goal``)."""
    return world.ball_in_goal()


def clip(v: float, limit: float = 1.0) -> float:
    return -limit if v < -limit else limit if v > limit else v


@dataclass
class PossessionMonitor:
    """Per-tick chin gap statistics of a control phase: mean, max, and whether the ball got lost."""

    n: int = 0
    total: float = 0.0
    largest: float = 0.0
    lost: bool = False

    def add(self, world) -> float:
        g = chin_gap(world)
        self.n += 1
        self.total += g
        if g > self.largest:
            self.largest = g
        if g > LOST_GAP:
            self.lost = True
        return g

    def summary(self, world) -> dict[str, float | bool]:
        """JSON scalars for ``Phase.data``."""
        return {
            "chin_gap_mean": self.total / self.n if self.n else chin_gap(world),
            "chin_gap_max": self.largest,
            "chin_gap_end": chin_gap(world),
            "ball_lost": self.lost,
        }
