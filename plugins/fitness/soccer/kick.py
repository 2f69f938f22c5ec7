"""f_BK, the kick term of the soccer world (paper eq. 2): the quality — power and precision — of the kick.

No mujoco import: the term reads the kick phase's ``KickReport`` (``pgrc_plugins.soccer.reports``):
the ball's displacement from the kick's start to its end, and how close the head came to the ball.
The term is continuous in what the robot and the ball do: a goal and the striking body part are
measured and reported (``goal``, ``head_strike``, ``striker`` in results.json, pgrc-compare and
Rerun) but add no step to the fitness — a fitness that jumps between goal, hit and miss cannot be
learned by finite differences (docs/soccer-world.md, "A kick a learner can climb").
"""

from __future__ import annotations

import math

from pgrc.options import measurement
from pgrc.world import FitnessTerm, Trace

from ...soccer.reports import KickReport
from .approach import FIELD_SPAN

CLOSENESS_WEIGHT = 0.1  # w_c: the share of f_BK that rewards reaching the ball at all
CLOSENESS_SCALE = 0.05  # m: the closeness exp(−gap/0.05) of a head that missed the ball by gap


def kick_quality(r: KickReport) -> float:
    """f_BK of a kick's report, in [0, 1] (0 for a non-finite report).

    With b₀ the ball at the kick's start, b₁ at its end, D = |goal center − b₀|, u the unit vector
    b₀ → goal center, Δ = b₁ − b₀, α the angle between Δ and u, gap the closest the head came to
    the ball (0 when it touched):

        power      P = clip(Δ·u / D, 0, 1)          the progress toward the goal, squashed
        precision  A = max(0, cos α)                 the aim
        closeness  C = exp(−gap / 0.05 m)            1 for every kick that touches the ball
        f_BK       = (1 − 0.1)·P·A + 0.1·C.

    P·A is continuous where the ball barely moves (α is undefined there, but P → 0), across the
    goal line (the kick ends when the ball enters the goal, with P = 1 as for a ball rolling past
    the posts), and across strikers. C gives a head that misses the ball a slope toward it.
    The precision is flat near α = 0 on purpose: the direction of a head kick varies by a few
    degrees between kicks 0.0025 half-widths apart even in the calmed world (docs/soccer-world.md),
    and a sharper aim term turned that into jumps of F; a goal needs |α| ≲ 15°, where A ≥ 0.97.
    """
    if not r.finite or not math.isfinite(r.head_gap):
        return 0.0
    power = min(1.0, max(0.0, r.progress / max(r.goal_distance, 1e-6)))
    precision = max(0.0, math.cos(r.angle_error))
    closeness = math.exp(-max(0.0, r.head_gap) / CLOSENESS_SCALE)
    value = (1.0 - CLOSENESS_WEIGHT) * power * precision + CLOSENESS_WEIGHT * closeness
    return min(1.0, max(0.0, value))


class KickTerm(FitnessTerm):
    """f_BK ∈ [0, 1] of the kick phase: ``kick_quality`` of its report; 0 if the kick did not run,
    fell, or the experiment failed."""

    name = "kick"
    world = "soccer"
    role = "kick"
    doc = "f_BK: the kick's power (progress toward the goal) times its precision (aim), and closeness to the ball"
    #: the KickReport's keys (b₀, b₁ the ball at the kick's start and end, u the unit vector b₀ → goal center)
    measurements = {
        "kick_progress": measurement("m", "(b₁ − b₀)·u, the ball's travel toward the goal (negative: away)",
                                     low=-FIELD_SPAN, high=FIELD_SPAN),
        "kick_goal_distance": measurement("m", "|goal center − b₀|", low=0, high=FIELD_SPAN, low_open=True),
        "kick_travel": measurement("m", "|b₁ − b₀|, the ball's travel", low=0, high=FIELD_SPAN),
        "kick_angle_error": measurement("rad", "angle between b₁ − b₀ and u (π if the ball did not move)", low=0,
                                        high=math.pi),
        "goal": measurement("", "the ball crossed the goal line between the posts", boolean=True),
        "head_strike": measurement("", "the ball was struck with the head", boolean=True),
        "kick_head_gap": measurement("m", "the closest the head came to the ball (0: it touched)", low=0,
                                     high=FIELD_SPAN),
    }

    def score(self, trace: Trace) -> float:
        phase = trace.finished("kick")
        if phase is None:
            return 0.0
        return kick_quality(KickReport.from_data(phase.data, phase.behavior))
