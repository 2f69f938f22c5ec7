"""The shifted world (``attack_left_shifted``, the 'real robot' of paper Fig. 7) in real MuJoCo."""

import numpy as np
import pytest

from pgrc.errors import ConfigError
from pgrc.presets import strategy_behaviors
from pgrc_plugins.soccer.robot import JOINT_NAMES
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.shifted import SHIFT, AttackLeftShifted

TILT1 = JOINT_NAMES.index("tilt1")


def _ctrl_after_a_head_step(scenario) -> list[float]:
    world = scenario.world_instance()
    world.reset(servo_noise=1e-12, rng=np.random.default_rng(0), settle=0.0)
    before = float(world.data.ctrl[TILT1])
    world.set_head(before - 0.3, 0.0, 0.0)
    out = []
    for _ in range(5):
        world.tick()
        out.append(float(world.data.ctrl[TILT1]) - before)
    return out


def test_the_servo_commands_arrive_latency_ticks_late():
    nominal, shifted = _ctrl_after_a_head_step(AttackLeft()), _ctrl_after_a_head_step(AttackLeftShifted())
    lag = int(SHIFT["latency_ticks"])
    assert nominal[0] < -0.01  # the nominal servo sees the step on the first tick
    assert all(abs(v) < 1e-6 for v in shifted[:lag])  # the shifted one only `lag` ticks later
    assert shifted[lag:] == pytest.approx(nominal[: len(nominal) - lag], abs=1e-6)


def test_the_shifted_world_differs_in_physics_and_noise_and_is_registered(registry):
    s = AttackLeftShifted()
    assert registry.scenario("attack_left_shifted") is AttackLeftShifted
    assert s.options.servo_noise > AttackLeft().options.servo_noise
    m, n = s.world_instance().model, AttackLeft().world_instance().model
    ball = lambda model: model.body("ball").mass[0]  # noqa: E731
    assert ball(m) == pytest.approx(SHIFT["ball_mass"]) and ball(n) < ball(m)
    assert m.actuator_gainprm[0, 0] == pytest.approx(SHIFT["servo_gain_scale"] * n.actuator_gainprm[0, 0])
    with pytest.raises(ConfigError, match="servo_noise"):
        AttackLeftShifted(servo_noise=0.0)


def test_a_strategy_runs_to_its_end_in_the_shifted_world_and_one_seed_gives_one_trace(registry):
    chain = strategy_behaviors("soccer")["S4"]
    s = AttackLeftShifted()
    from pgrc.params import ParameterSpace, split_groups
    from pgrc_plugins.soccer.gait import GAIT_GROUP
    from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP

    space = ParameterSpace.from_groups([GAIT_GROUP, CONTROL_GROUP, KICK_GROUP])
    params = split_groups(space.as_dict(space.init_unit()))
    behaviors = lambda: [b() for b in chain]  # noqa: E731  (strategy_behaviors gives the classes)
    a = s.run(behaviors(), params, np.random.default_rng(5))
    b = s.run(behaviors(), params, np.random.default_rng(5))
    assert a.status == "ok" and [p.outcome for p in a.phases] == ["done", "done", "done"]
    assert a.data["ball_final"] == b.data["ball_final"]
