"""f_BK is continuous in what the ball does: no step at the goal line, for the striker, or for a
ball that barely moves (docs/soccer-world.md, "A kick a learner can climb")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgrc.world import Phase, Trace
from pgrc_plugins.fitness.soccer.kick import KickTerm, kick_quality
from pgrc_plugins.soccer.reports import KickReport


def _report(progress: float, angle: float = 0.1, goal: bool = False, head: bool = True, gap: float = 0.0,
            distance: float = 0.8) -> KickReport:
    travel = abs(progress) / max(math.cos(angle), 1e-3)
    return KickReport(progress=progress, goal_distance=distance, travel=travel, angle_error=angle, goal=goal,
                      head_strike=head, head_gap=gap)


def test_f_bk_has_no_step_at_the_goal_line():
    """A ball stopped just short of the goal line, one that entered the goal and one that rolled
    past it score within the change of their progress, whatever the goal flag says."""
    short, goal = kick_quality(_report(0.799)), kick_quality(_report(0.8, goal=True))
    past = kick_quality(_report(0.801))
    assert abs(goal - short) < 0.002 and abs(past - goal) < 0.002
    assert kick_quality(_report(0.8, goal=True)) == kick_quality(_report(0.8, goal=False))


def test_f_bk_varies_by_small_amounts_for_small_changes_of_the_ball_along_a_sweep():
    """Along a sweep of the ball's end point, from no motion through the goal line and beyond, and
    of its direction error, neighboring kicks never differ by more than the sweep's slope allows."""
    progress = np.linspace(0.0, 1.2, 601)  # 2 mm apart
    values = [kick_quality(_report(p, goal=p >= 0.8)) for p in progress]
    assert max(abs(np.diff(values))) < 0.01
    angles = np.linspace(0.0, math.pi, 361)
    values = [kick_quality(_report(0.5, angle=a)) for a in angles]
    assert max(abs(np.diff(values))) < 0.01


def test_a_ball_that_barely_moves_scores_the_closeness_alone_whatever_its_direction():
    still = [kick_quality(_report(1e-6, angle=a)) for a in (0.0, 1.0, math.pi)]
    assert max(still) - min(still) < 1e-5
    assert still[0] == pytest.approx(0.1, abs=1e-5)  # the head touched it: closeness 1 of weight 0.1


def test_a_head_that_misses_the_ball_scores_more_the_closer_it_came():
    gaps = [0.0, 0.01, 0.05, 0.2]
    values = [kick_quality(_report(0.0, gap=g)) for g in gaps]
    assert values == sorted(values, reverse=True) and values[-1] < 0.01
    assert abs(kick_quality(_report(0.0, gap=1e-4)) - kick_quality(_report(0.0, gap=0.0))) < 1e-3


def test_power_and_precision_both_count():
    base = kick_quality(_report(0.4, angle=0.1))
    assert kick_quality(_report(0.6, angle=0.1)) > base  # farther toward the goal
    assert kick_quality(_report(0.4, angle=0.4)) < base  # the same progress, aimed worse
    assert kick_quality(_report(-0.3)) == kick_quality(_report(0.0))  # away from the goal: no power


def test_the_term_reads_the_kick_phase_report_and_an_absent_head_gap_means_it_touched():
    data = _report(0.6).data()
    data.pop("kick_head_gap")
    trace = Trace(phases=[Phase("head_straight_kick", "kick", outcome="done", data=data)])
    assert KickTerm().score(trace) == pytest.approx(kick_quality(_report(0.6)))
