"""f_BK, the kick term of the soccer world (paper eq. 2): ball travel toward the goal, direction, goal.

No mujoco import: the term reads the kick phase's ``KickReport`` (``pgrc_plugins.soccer.reports``):
the ball's displacement from the kick's start to its end, and whether the head struck it.
"""

from __future__ import annotations

import math

from pgrc.world import FitnessTerm, Trace

from ...soccer.reports import KickReport

PROGRESS_WEIGHT = 0.45
PRECISION_WEIGHT = 0.25
GOAL_WEIGHT = 0.30
PRECISION_TRAVEL = 0.3  # m: travel from which the direction counts fully
NON_HEAD_FACTOR = 0.5  # the kicks are head kicks: a ball struck by a leg scores half


class KickTerm(FitnessTerm):
    """f_BK ∈ [0, 1] of the kick phase.

    With b₀ the ball at the kick's start, b₁ at its end, D = |goal center − b₀|, u the unit vector
    b₀ → goal center, Δ = b₁ − b₀, α the angle between Δ and u, G = 1 if the ball crossed the goal
    line between the posts:

        progress  p = clip(Δ·u / D, 0, 1)
        precision a = max(0, cos α) · min(1, |Δ|/0.3)
        h         = 1 if the striker (the robot geom that gave the ball its largest impulse,
                    ``kick_motion.BallWatch``) is a head geom (neck, skull, head_front, chin), else 0.5
        f_BK      = h · (0.45·p + 0.25·a + 0.30·G),

    and f_BK = 0 if the kick did not run, fell, or the experiment failed. The factor h keeps
    learning from drifting toward paw kicks under a head-kick name.
    """

    name = "kick"
    world = "soccer"
    role = "kick"
    doc = "f_BK: ball travel toward the goal, angular error of its direction, goal scored"

    def score(self, trace: Trace) -> float:
        phase = trace.finished("kick")
        if phase is None:
            return 0.0
        r = KickReport.from_data(phase.data, phase.behavior)
        progress = min(1.0, max(0.0, r.progress / max(r.goal_distance, 1e-6)))
        precision = max(0.0, math.cos(r.angle_error)) * min(1.0, r.travel / PRECISION_TRAVEL)
        value = PROGRESS_WEIGHT * progress + PRECISION_WEIGHT * precision + GOAL_WEIGHT * float(r.goal)
        if not r.head_strike:
            value *= NON_HEAD_FACTOR
        return min(1.0, max(0.0, value)) if math.isfinite(value) else 0.0
