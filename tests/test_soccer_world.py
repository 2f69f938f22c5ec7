"""The MuJoCo soccer world: the robot stands, walks, turns; the scenario runs B1/B2 and fails safely."""

from __future__ import annotations

import math
import pickle

import mujoco
import numpy as np
import pytest

from pgrc.errors import ConfigError
from pgrc.world import Behavior
from pgrc_plugins.behaviors.soccer.approach import AligningApproach, FastApproach
from pgrc_plugins.fitness.soccer.approach import ApproachTerm
from pgrc_plugins.soccer.gait import GAIT_GROUP, LegKinematics, default_gait, leg_fk, legs_ik
from pgrc_plugins.soccer.robot import JOINT_NAMES, RobotGeometry
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.world import SoccerWorld

pytestmark = pytest.mark.slow  # MuJoCo soccer physics


@pytest.fixture(scope="module")
def world() -> SoccerWorld:
    return SoccerWorld()


def walk_for(world: SoccerWorld, command, seconds: float) -> tuple[float, float, float]:
    """Walk with ``command`` for ``seconds``; (dx, dy, unwrapped dheading) from the start."""
    world.reset(gait=default_gait())
    x0, y0, h0 = world.robot_pose()
    turned, last = 0.0, h0
    world.walk(*command)
    for _ in range(int(seconds / 0.008)):
        world.tick()
        h = world.robot_pose()[2]
        turned += math.atan2(math.sin(h - last), math.cos(h - last))
        last = h
        assert not world.fallen and not world.fault
    x, y, _ = world.robot_pose()
    return x - x0, y - y0, turned


def test_scene_xml_compiles_with_all_joints_and_servos():
    model = mujoco.MjModel.from_xml_string(AttackLeft().scene_xml())
    names = [model.actuator(i).name for i in range(model.nu)]
    assert names == list(JOINT_NAMES)
    assert model.opt.timestep == 0.002
    trunk = model.body("trunk").id
    assert model.body_subtreemass[trunk] == pytest.approx(1.6, abs=0.03)  # ERS-7: about 1.6 kg
    assert model.geom("chin").size[0] > 0 and model.geom("head_front").size[0] > 0


def test_robot_stands_still(world):
    world.reset(gait=default_gait())
    x0, y0, _ = world.robot_pose()
    for _ in range(125):  # 1 s
        world.tick()
    x, y, _ = world.robot_pose()
    assert not world.fallen and not world.fault
    assert world.trunk_height() > 0.09
    assert math.hypot(x - x0, y - y0) < 0.01


def test_walks_forward_at_least_15_cm_per_second_with_default_gait(world):
    dx, dy, _ = walk_for(world, (1, 0, 0), 3.0)
    assert dx / 3.0 >= 0.15
    assert abs(dy) < 0.5 * dx


def test_walks_sideways_and_backward(world):
    _, dy, _ = walk_for(world, (0, 1, 0), 2.0)
    assert dy > 0.1
    dx, _, _ = walk_for(world, (-1, 0, 0), 2.0)
    assert dx < -0.1


def test_turns_counter_clockwise_on_positive_omega(world):
    _, _, turned = walk_for(world, (0, 0, 1), 2.0)
    assert turned > 1.0


def test_leg_ik_round_trips_through_fk():
    kin = LegKinematics.of(RobotGeometry())
    rng = np.random.default_rng(0)
    q = np.column_stack([rng.uniform(-1.2, 0.5, 20 * 4), rng.uniform(0.0, 0.8, 80), rng.uniform(0.3, 1.9, 80)])
    for chunk in q.reshape(20, 4, 3):
        paws = leg_fk(kin, chunk)
        np.testing.assert_allclose(legs_ik(kin, paws), chunk, atol=1e-9)
        np.testing.assert_allclose(leg_fk(kin, legs_ik(kin, paws)), paws, atol=1e-12)


def test_gait_group_has_eleven_parameters_whose_defaults_are_in_bounds():
    assert GAIT_GROUP.name == "gait" and GAIT_GROUP.world == "soccer"
    assert len(GAIT_GROUP.parameters) == 11
    assert all(p.low <= p.init <= p.high for p in GAIT_GROUP.parameters)


@pytest.mark.parametrize("behavior", [FastApproach, AligningApproach])
def test_approach_behaviors_reach_the_ball(behavior):
    trace = AttackLeft().run([behavior()], {"gait": default_gait()}, np.random.default_rng(3))
    phase = trace.phases[0]
    assert trace.status == "ok" and phase.outcome == "done"
    bx, by = phase.data["ball_in_robot"]
    assert abs(bx - 0.20) <= 0.04 and abs(by) <= 0.03
    assert 0.3 < ApproachTerm().score(trace) <= 1.0


def test_aligning_approach_ends_facing_the_goal():
    trace = AttackLeft().run([AligningApproach()], {"gait": default_gait()}, np.random.default_rng(4))
    assert abs(trace.phases[0].data["heading_error_to_goal"]) <= 0.35


def test_same_seed_gives_an_identical_trace_and_other_seeds_differ():
    scenario = AttackLeft()
    params = {"gait": default_gait()}
    a = scenario.run([FastApproach()], params, np.random.default_rng(7), record=True)
    b = scenario.run([FastApproach()], params, np.random.default_rng(7), record=True)
    c = scenario.run([FastApproach()], params, np.random.default_rng(8), record=True)
    np.testing.assert_array_equal(a.frames.xpos, b.frames.xpos)
    assert a.phases[0].end_time == b.phases[0].end_time
    assert a.frames.xpos.shape != c.frames.xpos.shape or not np.array_equal(a.frames.xpos, c.frames.xpos)


def test_record_fills_frames_of_every_body_and_the_ball():
    trace = AttackLeft().run([FastApproach()], {"gait": default_gait()}, np.random.default_rng(1), record=True)
    f = trace.frames
    n = len(f.time)
    assert n > 10 and f.xpos.shape == (n, len(f.body_names), 3) and f.xquat.shape == (n, len(f.body_names), 4)
    assert f.extra["ball"].shape == (n, 3) and "trunk" in f.body_names


def test_nan_gait_parameter_returns_a_failed_trace():
    gait = {**default_gait(), "period": float("nan")}
    trace = AttackLeft().run([FastApproach()], {"gait": gait}, np.random.default_rng(0))
    assert trace.status == "failed" and "gait.period" in trace.error
    assert ApproachTerm().score(trace) == 0.0


class ExplodingServos(Behavior):
    """Sets absurd servo gains and targets: the simulation diverges."""

    name = "exploding_servos"
    role = "approach"
    world = "soccer"
    timeout = 2.0

    def start(self, world, params, rng):
        world.model.actuator_gainprm[:, 0] = 1e12
        world.model.actuator_biasprm[:, 1] = -1e12
        world.model.actuator_forcerange[:] = (-1e12, 1e12)

    def act(self, world, rng):
        world.set_joint_targets({name: 2.0 * (-1) ** i for i, name in enumerate(JOINT_NAMES)})


def test_diverging_simulation_returns_a_failed_trace_not_an_exception():
    scenario = AttackLeft()
    trace = scenario.run([ExplodingServos(), FastApproach()], {}, np.random.default_rng(0))
    assert trace.status == "failed" and trace.error
    assert trace.phases[0].outcome == "failed" and trace.phases[1].outcome == "skipped"
    after = scenario.run([FastApproach()], {}, np.random.default_rng(0))  # the world is rebuilt
    assert after.status == "ok" and after.phases[0].outcome == "done"


class Collapse(Behavior):
    """Folds all legs: the robot drops onto its belly."""

    name = "collapse"
    role = "approach"
    world = "soccer"
    timeout = 3.0

    def act(self, world, rng):
        world.set_joint_targets({f"{leg}_J1": 1.5 for leg in ("FL", "FR")} | {f"{leg}_J2": 1.5 for leg in ("FL", "FR", "RL", "RR")})


def test_a_fall_ends_the_chain_and_skips_later_phases():
    trace = AttackLeft().run([Collapse(), FastApproach()], {}, np.random.default_rng(0))
    assert trace.status == "ok"
    assert [p.outcome for p in trace.phases] == ["fell", "skipped"]
    assert trace.data["summary"]["fell"] is True


def test_scenario_pickles_and_runs_after_unpickling():
    scenario = AttackLeft(servo_noise=0.0)
    scenario.run([FastApproach()], {}, np.random.default_rng(0))  # builds its world
    clone = pickle.loads(pickle.dumps(scenario))
    assert clone.options.servo_noise == 0.0
    a = scenario.run([FastApproach()], {}, np.random.default_rng(5))
    b = clone.run([FastApproach()], {}, np.random.default_rng(5))
    assert a.phases[0].end_time == b.phases[0].end_time


def test_unknown_scenario_option_names_the_valid_ones():
    with pytest.raises(ConfigError, match=r"^unknown key .scenario.options.ball_distanse.; valid keys of scenario.options: ball_distance, "):
        AttackLeft(ball_distanse=0.4)


@pytest.mark.parametrize("key, value, valid", [
    ("friction_noise", 5, r"\[0, 1\)"),
    ("friction_noise", 1.0, r"\[0, 1\)"),
    ("robot_jitter", -0.01, r"\[0, 0.2\]"),
    ("servo_noise", float("nan"), r"\[0, 0.1\]"),
    ("heading_jitter", float("inf"), r"\[0, 3.14159\]"),
    ("settle", 1e9, r"\[0, 5\]"),
    ("ball_distance", 0.05, r"\[0.2, 2\]"),
    ("ball_distance", 30.0, r"\[0.2, 2\]"),
    ("goal_line", 0.2, r"\[0.5, 5\]"),
    ("servo_bias", "0.01", r"\[0, 0.2\]"),
    ("ball_jitter", True, r"\[0, 0.2\]"),
])
def test_absurd_scenario_options_are_refused_in_one_line(key, value, valid):
    with pytest.raises(ConfigError, match=rf"^scenario.options.{key}={value!r} is invalid; valid: a number in {valid}") as err:
        AttackLeft(**{key: value})
    assert "\n" not in str(err.value)


def test_options_defaults_are_the_documented_ones():
    o = AttackLeft().options
    assert (o.ball_distance, o.friction_noise, o.settle, o.goal_line) == (0.5, 0.1, 0.2, 2.5)  # goal_line: docs/soccer-world.md, "Goal distance"
    assert AttackLeft(settle=5.0, friction_noise=0.99).options.settle == 5.0  # the bounds themselves are valid


def test_plugins_register_the_soccer_world():
    from pgrc.plugins import Registry, make_plugin_manager

    registry = Registry().collect(make_plugin_manager())
    assert {"fast_approach", "aligning_approach"} <= set(registry.behaviors.names("soccer"))
    assert "attack_left" in registry.scenarios.names()
    assert "approach" in registry.terms.names("soccer")
    assert "gait" in registry.groups.names("soccer")


def test_servo_targets_move_no_faster_than_the_speed_limits(world):
    world.reset(gait=default_gait())  # no servo noise or bias by default
    before = world.data.ctrl.copy()
    world.set_joint_targets({"pan": 1.5, "FL_J1": 2.0, "tilt1": -1.2})
    world.tick()
    step = np.abs(world.data.ctrl - before)
    index = {name: i for i, name in enumerate(JOINT_NAMES)}
    assert step[index["pan"]] == pytest.approx(10.1 * 0.008)
    assert step[index["FL_J1"]] == pytest.approx(4.9 * 0.008)
    assert step[index["tilt1"]] == pytest.approx(3.2 * 0.008)


def test_plugin_modules_import_without_mujoco():
    import subprocess
    import sys

    code = (
        "import sys; from pgrc.plugins import load_registry; r = load_registry(); "
        "assert len(r.behaviors.names('soccer')) == 7 and len(r.terms.names('soccer')) == 3; "
        "assert 'mujoco' not in sys.modules, 'plugin discovery imported mujoco'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_striking_head_geoms_meet_the_ball_through_soft_damped_contact_pairs_the_chin_through_the_balls_own(world):
    """docs/soccer-world.md, "A kick a learner can climb": skull and head front have explicit
    pairs with the ball (20 ms, damping ratio 1, friction 0.2, sliding only); the chin keeps the
    ball's contact (6 ms, 0.4, friction 0.5), which traps it."""
    m = world.model
    names = [m.pair(i).name for i in range(m.npair)]
    assert names == ["ball_skull", "ball_head_front"]
    for i in range(m.npair):
        assert tuple(m.pair_solref[i]) == pytest.approx((0.020, 1.0))
        assert tuple(m.pair_solimp[i][:3]) == pytest.approx((0.5, 0.95, 0.01))
        assert m.pair_friction[i][0] == pytest.approx(0.2) and m.pair_dim[i] == 3
    chin = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "chin")
    assert chin not in set(m.pair_geom1) | set(m.pair_geom2)


def test_the_head_ball_pairs_friction_follows_the_experiments_friction_scale_and_a_snapshot_restores_it(world):
    world.reset(gait=default_gait(), friction_scale=1.1)
    assert world.model.pair_friction[:, 0] == pytest.approx([0.22, 0.22])
    snap = world.snapshot()
    world.reset(gait=default_gait(), friction_scale=0.9)
    assert world.model.pair_friction[:, 0] == pytest.approx([0.18, 0.18])
    world.restore(snap)
    assert world.model.pair_friction[:, 0] == pytest.approx([0.22, 0.22])
    world.reset(gait=default_gait())
    assert world.model.pair_friction[:, 0] == pytest.approx([0.2, 0.2])


def test_without_pairs_the_scene_is_the_world_before_the_calmer_contact():
    from pgrc_plugins.soccer.field import HeadBallContact, SceneOptions, scene_xml

    assert "<pair" not in scene_xml(SceneOptions(head_contact=HeadBallContact(geoms=())))
    assert "<pair" not in scene_xml(SceneOptions(), robot=False)  # the coasting ball's model has no robot
