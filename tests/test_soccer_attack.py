"""Ball control, head kicks and the full attacker task in the real MuJoCo soccer world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgrc.errors import ConfigError, PluginError
from pgrc.params import ParameterSpace, split_groups
from pgrc.presets import strategy_behaviors
from pgrc.world import Behavior, Phase, Trace
from pgrc_plugins.behaviors.soccer import Kick, KickReport
from pgrc_plugins.behaviors.soccer.approach import FastApproach
from pgrc_plugins.behaviors.soccer.control import HEAD_DOWN_TIME, GradualReach, RotationalCarry
from pgrc_plugins.behaviors.soccer.kicks import HeadSpanningKick, HeadStraightKick, LateralHeadKick
from pgrc_plugins.fitness.soccer.control import ControlTerm
from pgrc_plugins.fitness.soccer.kick import KickTerm
from pgrc_plugins.soccer.ballcontrol import TRAP_X
from pgrc_plugins.soccer.gait import GAIT_GROUP
from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP, reference_kick
from pgrc_plugins.soccer.kick_motion import HEAD_GEOMS, BallWatch
from pgrc_plugins.soccer.scenario import AttackLeft

pytestmark = pytest.mark.slow  # MuJoCo soccer physics

STRATEGIES = strategy_behaviors("soccer")  # conf/strategies/paper.yaml: S1..S5


@pytest.fixture(scope="module")
def params():
    space = ParameterSpace.from_groups([GAIT_GROUP, CONTROL_GROUP, KICK_GROUP])
    return split_groups(space.as_dict(space.init_unit()))


@pytest.fixture(scope="module")
def reference(params):
    """The reference start (``start.from=reference``): the searched kick. The tests that pin what
    the kicks are capable of (B6 stronger than B5, B7 to the left) use it: the hand-tuned start
    ⁰X is deliberately cruder (docs/soccer-world.md, "Starts")."""
    return {**params, "kick": reference_kick()}


@pytest.fixture(scope="module")
def ball_at_chin():
    """The robot right behind the ball: the ball starts at the trap point."""
    return AttackLeft(ball_distance=TRAP_X, ball_jitter=0.005)


def test_groups_have_the_papers_sizes():
    assert len(CONTROL_GROUP.parameters) == 4
    assert len(KICK_GROUP.parameters) == 23


def test_chin_trap_holds_the_ball_through_a_turn(params, ball_at_chin):
    trace = ball_at_chin.run([RotationalCarry], params, np.random.default_rng(3))
    phase = trace.phase("control")
    assert phase.outcome == "done"
    turned = abs(phase.data["robot_pose"][2])
    assert turned > math.radians(45)
    assert phase.data["chin_gap_max"] < 0.04  # m, from the moment the chin is down
    assert not phase.data["ball_lost"]
    assert phase.end_time - phase.start_time > HEAD_DOWN_TIME


@pytest.mark.parametrize("kick", [HeadStraightKick, HeadSpanningKick, LateralHeadKick])
def test_each_kick_moves_the_ball(params, ball_at_chin, kick):
    # seed 3: from the trap point (no approach before B4) the kicks move the ball > 0.05 m in 6/10
    # (B5), 7/10 (B6) and 9/10 (B7) of seeds 0-9 (seed 3: 1.06, 1.38 and 0.84 m); from the
    # approach's end states (the strategies), in 10/10.
    trace = ball_at_chin.run([GradualReach, kick], params, np.random.default_rng(3))
    control, phase = trace.phases
    assert control.outcome == "done"
    assert phase.outcome == "done"
    assert phase.data["kick_travel"] > 0.05  # m
    assert 0.0 <= KickTerm().score(trace) <= 1.0


def test_straight_kick_goes_forward_and_lateral_kick_goes_left(reference):
    """From the same B1 B4 end states (robot not turned, goal at its left): B5 sends the ball ahead,
    B7 (S3) forward-left — measured mean lateral push ≈ 0.6-0.8 m (seeds 0-9, 100-109), B5's ≈ 0."""
    params = reference
    seeds = range(6)
    moves = {}
    for kick in (HeadStraightKick, LateralHeadKick):
        runs = [AttackLeft().run([FastApproach, GradualReach, kick], params, np.random.default_rng(s)) for s in seeds]
        assert all(t.phase("kick").outcome == "done" for t in runs)
        moves[kick] = np.array([np.subtract(t.phase("kick").data["kick_ball_end"], t.phase("kick").data["kick_ball_start"]) for t in runs])
    sx, sy = moves[HeadStraightKick].mean(axis=0)
    lx, ly = moves[LateralHeadKick].mean(axis=0)
    assert sx > abs(sy)  # the robot faces +x: a straight kick goes ahead
    assert ly > 0.5 and ly > sy + 0.4  # a lateral kick goes left (the goal is at the left)
    assert sum(dy > 0.3 for dy in moves[LateralHeadKick][:, 1]) >= 4


class _QuickCarry(RotationalCarry):
    """B3 with no time to turn: it must time out."""

    timeout = 0.3


def test_a_chain_whose_control_times_out_ends_with_the_kick_skipped_and_scored_0(params):
    trace = AttackLeft().run([FastApproach, _QuickCarry, HeadStraightKick], params, np.random.default_rng(1))
    assert [p.outcome for p in trace.phases] == ["done", "timeout", "skipped"]
    assert trace.status == "ok"
    assert KickTerm().score(trace) == 0.0
    assert 0.0 <= ControlTerm().score(trace) <= 0.5  # a timed-out control is scored at most half


def test_terms_are_0_when_their_phase_did_not_run():
    trace = Trace(phases=[Phase("fast_approach", "approach", outcome="fell")])
    assert ControlTerm().score(trace) == 0.0
    assert KickTerm().score(trace) == 0.0


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_each_strategy_runs_to_the_end_with_terms_in_0_1(params, name):
    trace = AttackLeft().run(STRATEGIES[name], params, np.random.default_rng(11))
    assert trace.status == "ok"
    assert [p.outcome for p in trace.phases] == ["done", "done", "done"]
    for term in (ControlTerm(), KickTerm()):
        assert 0.0 <= term.score(trace) <= 1.0
    kick = trace.phase("kick")
    assert kick.end_time - kick.start_time <= 3.0 + 0.008 + 1e-6  # kick + roll, within one control tick
    assert trace.phase("control").end_time - trace.phase("control").start_time <= 4.0 + 1e-6


class _RollIntoGoal(Behavior):
    """Test kick: the ball set rolling at 1.5 m/s toward the goal mouth from 0.4 m before it."""

    name, role, groups, world, timeout = "roll_into_goal", "kick", (), "soccer", 3.5

    def start(self, world, params, rng):
        super().start(world, params, rng)
        gx, gy = world.goal_center
        world.place_ball(gx, gy - 0.4, vy=1.5)
        self.watch = BallWatch(start=world.ball_position(), t0=world.time)

    def act(self, world, rng):
        self.watch.update(world)

    def done(self, world):
        return self.watch.over(world, 0.0)

    def measurements(self, world):
        return self.watch.summary(world)


def test_a_ball_rolled_into_the_goal_is_a_goal_in_the_summary_and_in_f_bk(params):
    trace = AttackLeft().run([_RollIntoGoal], params, np.random.default_rng(0))
    summary = trace.data["summary"]
    assert summary["goal"] is True and summary["kick_outcome"] == "done"
    assert {"goal", "ball_travel", "ball_progress", "angle_error_deg", "peak_speed", "striker", "head_strike"} <= set(summary)
    assert summary["striker"] == "" and summary["head_strike"] is False  # nobody of the robot touched it
    assert summary["angle_error_deg"] < 5 and summary["ball_progress"] > 0.3
    # f_BK: nobody struck it, but its progress to the goal line and its aim count in full
    assert KickTerm().score(trace) > 0.6


def test_a_skipped_kick_records_no_goal(params):
    trace = AttackLeft().run([FastApproach, _QuickCarry, HeadStraightKick], params, np.random.default_rng(1))
    assert trace.data["summary"]["goal"] is False


def test_spanning_kick_is_less_precise_than_the_straight_kick_and_no_longer_stronger(reference):
    """B6 (S2) vs B5 (S1) from the same control end states (seeds 0-9), the goal far (5 m) so that no
    net stops the ball. With the calmer head–ball contact (docs/soccer-world.md, "A kick a learner
    can climb") the pan sweep's side push slides on the ball (friction 0.2): B6 errs more in
    direction but rolls the ball less far (measured: angle error 12.2° vs 9.1°, travel 2.11 vs
    2.39 m, peak 1.55 vs 1.70 m/s; before the change it went farther, 1.21 vs 0.89 m)."""
    seeds = range(10)
    kick = {name: [AttackLeft(goal_line=5.0).run(STRATEGIES[name], reference, np.random.default_rng(s)).phase("kick").data for s in seeds]
            for name in ("S1", "S2")}
    mean = lambda name, key: np.mean([d[key] for d in kick[name]])  # noqa: E731
    assert mean("S2", "kick_angle_error") > mean("S1", "kick_angle_error") + math.radians(2)
    assert mean("S2", "kick_travel") < mean("S1", "kick_travel")
    assert mean("S1", "kick_travel") > 2.0 and mean("S2", "kick_peak_speed") > 1.3  # both strong head kicks


def _kick_trace(head_strike: bool) -> Trace:
    data = {"kick_progress": 0.6, "kick_goal_distance": 1.2, "kick_angle_error": 0.1, "kick_travel": 0.6, "goal": False}
    data.update(head_strike=head_strike, striker="head_front" if head_strike else "FR_paw")
    trace = Trace(phases=[Phase("head_straight_kick", "kick", outcome="done", data=data)])
    trace.status = "ok"
    return trace


def test_the_striking_body_part_is_reported_but_does_not_change_f_bk():
    head, paw = KickTerm().score(_kick_trace(True)), KickTerm().score(_kick_trace(False))
    assert head > 0.3
    assert paw == head


@pytest.mark.parametrize("name", ["S1", "S2", "S3"])
def test_default_kicks_strike_the_ball_with_the_head(params, name):
    """B5, B6, B7 are head kicks: with the defaults the striker (the geom that pushed the ball most
    in the hardest-hit tick) is a head geom in every kick of seeds 0-9 and 100-109, and no chain falls."""
    kicks = [AttackLeft().run(STRATEGIES[name], params, np.random.default_rng(seed)).phase("kick") for seed in range(8)]
    assert all(k.outcome == "done" for k in kicks)
    assert all(k.data["head_strike"] == (k.data["striker"] in HEAD_GEOMS) for k in kicks)
    assert sum(k.data["head_strike"] for k in kicks) >= 7, [k.data["striker"] for k in kicks]


class _FrontRightSwing(Behavior):
    """Test kick: the ball placed just ahead of the front-right paw, then FR_J1 swung forward."""

    name, role, groups, world, timeout = "fr_swing", "kick", (), "soccer", 1.0

    def start(self, world, params, rng):
        super().start(world, params, rng)
        x, y, heading = world.robot_pose()
        fx, fy = 0.16, -0.085  # robot frame: ahead of the front-right paw
        c, s = math.cos(heading), math.sin(heading)
        world.place_ball(x + c * fx - s * fy, y + s * fx + c * fy)
        self.watch = BallWatch(start=world.ball_position(), t0=world.time)  # it turns the contact probe on
        world.stand()

    def act(self, world, rng):
        if world.time - self.watch.t0 > 0.1:
            world.set_joint_targets({"FR_J1": math.radians(90.0), "FR_J3": math.radians(10.0)})
        self.watch.update(world)

    def done(self, world):
        return world.time - self.watch.t0 > 0.8

    def measurements(self, world):
        return self.watch.summary(world)


def test_the_striker_is_the_geom_that_pushed_the_ball_even_between_ticks(params):
    """A paw swung into the ball is the striker and the only geom credited, though the strike is
    shorter than a control tick (measured: FR_paw, 1.94 m/s, the ball rolls 1.17 m)."""
    trace = AttackLeft(ball_distance=0.6).run([_FrontRightSwing], params, np.random.default_rng(0))
    kick = trace.phase("kick").data
    assert kick["kick_travel"] > 0.05, kick
    assert kick["striker"].startswith("FR_") and not kick["head_strike"], kick
    assert kick["striker_dv"] > 0.1
    assert set(kick["kick_impulse"]) <= {g for g in kick["kick_impulse"] if g.startswith("FR_")}


def test_goal_line_option_moves_the_goal_and_refuses_one_behind_the_ball(params):
    near = AttackLeft(goal_line=1.0)
    world = near.world_instance()
    assert world.goal_center == (0.5, 1.0)
    assert 'name="goal_opp' in near.scene_xml() and near.scene_xml() != AttackLeft().scene_xml()
    trace = near.run([_RollIntoGoal], params, np.random.default_rng(0))  # rolled from 0.4 m before y = 1.0
    assert trace.data["summary"]["goal"] is True
    with pytest.raises(ConfigError, match="scenario.options.goal_line"):
        AttackLeft(goal_line=0.2)


class _Nod(Kick):
    """A newcomer's kick: only the motion (raise the head, then bring it down on the ball)."""

    name, groups, motion_time = "nod", (), 0.6

    def move(self, world, t):
        world.set_head(math.radians(-20.0 if t < 0.3 else -75.0), 0.0, 0.0)


def test_a_kick_written_on_the_public_base_reports_what_f_bk_reads(params, ball_at_chin):
    trace = ball_at_chin.run([GradualReach, _Nod], params, np.random.default_rng(3))
    kick = trace.phase("kick")
    assert kick.outcome == "done"
    report = KickReport.from_data(kick.data, "nod")
    assert report.finite and report.goal_distance > 0.6 and 0.0 <= report.angle_error <= math.pi  # goal line 0.8 m
    assert report.travel == pytest.approx(math.dist(kick.data["kick_ball_start"], kick.data["kick_ball_end"]))
    assert kick.end_time - kick.start_time >= 0.6 + 0.3  # the motion, then SETTLE before the ball may rest
    assert 0.0 <= KickTerm().score(trace) <= 1.0


class _Mute(Behavior):
    """A kick that reports only some of the KickReport keys."""

    name, role, groups, world, timeout = "mute_kick", "kick", (), "soccer", 0.2

    def act(self, world, rng):
        pass

    def measurements(self, world):
        return {"kick_travel": 0.0, "goal": False}


def test_a_kick_without_its_report_fails_in_one_line_naming_it_and_the_missing_keys(params):
    with pytest.raises(PluginError) as err:
        AttackLeft().run([_Mute], params, np.random.default_rng(0))
    message = str(err.value)
    assert message.startswith("kick 'mute_kick': its measurements(world) lack kick_progress, kick_goal_distance, "
                              "kick_angle_error, head_strike of the soccer world's KickReport;"), message
    assert "pgrc_plugins.behaviors.soccer.Kick" in message and "\n" not in message


def test_measurements_must_be_a_mapping(params):
    class _Bad(_Mute):
        def measurements(self, world):
            return [1.0]

    with pytest.raises(PluginError, match=r"behavior 'mute_kick': measurements\(world\) returned list"):
        AttackLeft().run([_Bad], params, np.random.default_rng(0))


def test_a_kick_report_round_trips_through_phase_data():
    report = KickReport(progress=0.5, goal_distance=1.4, travel=0.6, angle_error=0.2, goal=False, head_strike=True)
    assert KickReport.from_data(report.data()) == report
    with pytest.raises(PluginError, match="kick_travel='far' must be a number"):
        KickReport.from_data({**report.data(), "kick_travel": "far"}, "k")


@pytest.mark.parametrize("kick, evaluator, message", [
    ("half_kick", "serial", "pgrc: error: strategies.S6: kick 'half_kick': its measurements(world) lack kick_progress, "),
    ("silent_kick", "process", "pgrc: error: strategies.S6: kick 'silent_kick' reports nothing: "),  # before any experiment
])
def test_a_run_with_a_kick_that_breaks_the_report_contract_stops_with_one_line(tmp_path, kick, evaluator, message):
    """Not a failed experiment per kick and a normal table with exit 0: the first kick experiment
    stops the run with one line naming the kick, whatever the evaluator."""
    import os
    import subprocess
    from pathlib import Path

    from conftest import command

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent / "plugins")}
    proc = subprocess.run(
        command("pgrc") + ["plugins=[mute_kick]", "~strategies", f"+strategies.S6=[fast_approach,rotational_carry,{kick}]",
                           "budget.factor=2", "final.repeats=1", f"evaluator={evaluator}",
                           "rerun=off", "progress=false", f"hydra.run.dir={tmp_path / 'run'}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(message) and proc.stderr.count("\n") == 1, proc.stderr
