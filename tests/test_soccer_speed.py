"""The soccer world's fast paths (``field.SpeedSettings``, docs/reports/speed.md) against the reference
paths they replace, in the real MuJoCo world, and the speed benchmarks' smoke runs."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pgrc.params import ParameterSpace, split_groups
from pgrc.presets import strategy_behaviors
from pgrc_plugins.soccer import world as world_module
from pgrc_plugins.soccer.field import REFERENCE_SPEED, SceneOptions, SpeedSettings, scene_xml
from pgrc_plugins.soccer.gait import GAIT_GROUP
from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.world import SoccerWorld

from test_soccer_attack import _FrontRightSwing

pytestmark = pytest.mark.slow  # MuJoCo soccer physics

ROOT = Path(__file__).resolve().parents[1]
STRATEGIES = strategy_behaviors("soccer")


@pytest.fixture(scope="module")
def params():
    """The tuned start (start.from=tuned): its kick rolls the ball far enough to coast (the first try's barely does)."""
    from pgrc_plugins.soccer.groups_attack import tuned_kick

    space = ParameterSpace.from_groups([GAIT_GROUP, CONTROL_GROUP, KICK_GROUP])
    out = split_groups(space.as_dict(space.init_unit()))
    out["kick"].update(tuned_kick())
    return out


def scenario(speed: SpeedSettings, **options) -> AttackLeft:
    sc = AttackLeft(**options)
    sc.scene = dataclasses.replace(sc.scene, speed=speed)
    return sc


def test_an_unknown_speed_choice_names_the_valid_ones():
    with pytest.raises(ValueError, match="SpeedSettings.probe='fast' is invalid; valid: sensor, python"):
        SpeedSettings(probe="fast")
    with pytest.raises(ValueError, match="timestep"):
        SoccerWorld(SceneOptions(timestep=0.003))


def test_the_ball_only_scene_has_no_robot_and_the_python_probe_no_sensors():
    assert 'name="trunk"' not in scene_xml(SceneOptions(), robot=False)
    sensors = '<contact name="ball_'  # the contact sensors (the head–ball pairs are <pair name="ball_...)
    assert sensors in scene_xml(SceneOptions()) and sensors not in scene_xml(SceneOptions(speed=REFERENCE_SPEED))


@pytest.mark.parametrize("chain", ["FR", "S1"])
def test_the_sensor_probe_credits_the_same_striker_as_the_python_probe(params, chain):
    """The contact sensors give the forces the per-contact Python loop gave: the same striker, the
    same Δv to the last bit (measured on the paw swing and S1 seeds 0-2 and S3 seeds 0-2)."""
    kicks = []
    for probe in ("python", "sensor"):
        speed = SpeedSettings(probe=probe, settle="simulate", coast="world")
        if chain == "FR":
            trace = scenario(speed, ball_distance=0.6).run([_FrontRightSwing], params, np.random.default_rng(0))
        else:
            trace = scenario(speed).run(STRATEGIES["S1"], params, np.random.default_rng(1))
        kicks.append(trace.phase("kick").data)
    python, sensor = kicks
    assert sensor["striker"] == python["striker"] and sensor["striker"]
    assert sensor["striker_dv"] == python["striker_dv"]
    assert sensor["kick_impulse"] == python["kick_impulse"]
    assert sensor["kick_travel"] == python["kick_travel"]


def test_a_coasting_ball_ends_where_the_whole_world_would_have_rolled_it(params):
    """End within 2 ticks, travel within 3 mm, same goal, peak speed and striker (measured on S4 seed
    0 with the calmer head–ball contact: a 2.45 m roll, 2.0 mm apart, the coasted ball judged at
    rest 2 ticks later, at 0.0486 against 0.0482 m/s; 0.1 mm on the 0.7 m rolls before: the solver
    with the robot's constraints differs in the last digits, and a longer roll adds them up)."""
    ends = []
    for coast in ("world", "ball"):
        sc = scenario(SpeedSettings(probe="sensor", settle="simulate", coast=coast))
        trace = sc.run(STRATEGIES["S4"], params, np.random.default_rng(0), record=True)
        ends.append((trace.phase("kick"), trace, len(sc._world.coast_track)))
    (world_kick, world_trace, n_world), (ball_kick, ball_trace, n_ball) = ends
    assert n_world == 0 and n_ball > 50  # the ball coasted most of its roll
    assert ball_kick.outcome == world_kick.outcome == "done"
    assert ball_kick.end_time == pytest.approx(world_kick.end_time, abs=2 * 0.008 + 1e-9)
    assert ball_kick.data["kick_travel"] == pytest.approx(world_kick.data["kick_travel"], abs=3e-3)
    for key in ("goal", "striker", "kick_peak_speed"):
        assert ball_kick.data[key] == world_kick.data[key]
    # the recording holds every tick, the coasted ones with the ball moving on
    assert abs(len(ball_trace.frames.time) - len(world_trace.frames.time)) <= 2
    assert np.all(np.diff(ball_trace.frames.time) > 0)
    ball = ball_trace.frames.extra["ball"]
    assert np.linalg.norm(ball[-1, :2] - world_trace.frames.extra["ball"][-1, :2]) < 3e-3


def test_a_restored_settle_gives_the_same_trace_whether_or_not_it_was_cached(params):
    world_module._SETTLED.clear()
    restore = SpeedSettings(settle="restore")
    first = scenario(restore).run(STRATEGIES["S1"][:1], params, np.random.default_rng(5))
    again = scenario(restore).run(STRATEGIES["S1"][:1], params, np.random.default_rng(5))
    assert len(world_module._SETTLED) == 1
    drop = lambda data: {k: v for k, v in data.items() if k != "wall_time"}  # noqa: E731
    assert drop(first.data) == drop(again.data) and first.phases[0].data == again.phases[0].data


def test_a_restored_start_stands_where_the_simulated_settle_stands(params):
    """Moved to the experiment's start pose, the restored state is the simulated settle's within
    the servo bias: trunk within 2 mm and 0.02 rad, ball at rest at its spot."""
    rng_args = dict(robot_pose=(0.05, -0.02, 0.4), ball_xy=(0.6, 0.1), friction_scale=1.05)
    poses = []
    for settle in ("simulate", "restore"):
        w = SoccerWorld(SceneOptions(speed=SpeedSettings(settle=settle)))
        w.reset(**rng_args)
        assert w.time == 0.0 and not w.fallen
        poses.append((w.robot_pose(), w.trunk_height(), w.ball_position(), w.joint_angles()))
    (p1, z1, b1, q1), (p2, z2, b2, q2) = poses
    assert math.hypot(p1[0] - p2[0], p1[1] - p2[1]) < 2e-3 and abs(p1[2] - p2[2]) < 0.02
    assert abs(z1 - z2) < 2e-3
    assert np.allclose(b1, b2) and np.allclose(b1[:2], (0.6, 0.1))
    assert np.abs(q1 - q2).max() < 0.02


def test_bench_world_tiny_compares_two_settings_and_writes_its_figures(tmp_path):
    out = tmp_path / "bench.json"
    done = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "bench_world.py"), "--tiny", "--compare", "reference", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(out.read_text())
    assert set(report["speed"]) == {"old", "new"}
    assert report["settings"]["old"]["probe"] == "python" and report["settings"]["new"]["probe"] == "sensor"
    assert report["settings"]["new"]["coast"] == "ball" and report["settings"]["new"]["settle"] == "simulate"
    for figures in report["speed"].values():
        assert 0.0 < figures["throughput_vs_replay"] and figures["real_time_factor"] > 1.0
    assert {"gait forward (m/s)", "B2 time to ball (s)", "S4 F", "S5 kick angle (deg)"} <= set(report["behavior"]["figures"])
    assert "behavior check" in done.stdout


def test_bench_protocol_tiny_runs_both_executables(tmp_path):
    pgrc = str(Path(sys.executable).with_name("pgrc"))
    done = subprocess.run(
        [sys.executable, str(ROOT / "experiments" / "bench_protocol.py"), "--tiny", "--before", pgrc, "--after", pgrc,
         "--out", str(tmp_path / "p.json")],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads((tmp_path / "p.json").read_text())
    assert len(report["runs"]["before"]) == len(report["runs"]["after"]) == 1
    assert report["speedup"] > 0
