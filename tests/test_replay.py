"""``pgrc-replay`` reads run directories it cannot trust: a bad results.json, a parameter outside
its bounds or missing, a strategy name that is a path, a run that needs its plugins.

Run directories are real runs (synthetic, composed by Hydra in process; the soccer world through
the console scripts in the slow tier), edited as a crash or a hand edit leaves them. The plugin
world is a real package module on ``sys.path``, named in the run's ``plugins`` as a user does.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pgrc.errors import PgrcError
from pgrc_plugins.rerun.replay import main, replay, safe_name

from conftest import command, hydra_run

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=1",
         "progress=false"]


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("replay") / "run"
    hydra_run(run, SMALL)
    return run


def edited(run: Path, tmp_path: Path, edit) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    results = json.loads((copy / "results.json").read_text())
    edit(results)
    from pgrc.runs.journal import sealed

    # digest recomputed (it has no key: a forger can): what replay checks beyond it
    (copy / "results.json").write_text(json.dumps(sealed(results)))
    return copy


def replay_error(capsys, *args: str) -> str:
    """The one stderr line of ``pgrc-replay ARGS`` failing with exit code 2."""
    with pytest.raises(SystemExit) as exit_:
        main([*map(str, args)])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert exit_.value.code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith("pgrc-replay: error: ")
    return lines[0]


@pytest.mark.parametrize("content, words", [
    ("[1, 2]", ["JSON list, not an object"]),
    ('{"scenario": "synthetic", "strat', ["cannot read"]),
    ('{"scenario": "synthetic", "strategies": []}', ["'strategies'", "not an object"]),
    ('{"scenario": "synthetic", "config": [1]}', ["'config'", "not an object"]),
])
def test_an_unusable_results_json_is_one_line_and_exit_2(content, words, tmp_path, capsys):
    (tmp_path / "results.json").write_text(content)
    for arg in (tmp_path, tmp_path / "results.json"):
        line = replay_error(capsys, arg)
        assert all(w in line for w in words), line


def test_a_parameter_outside_its_bounds_names_it_its_value_and_the_bounds(synthetic_run, tmp_path, capsys):
    from pgrc_plugins.synthetic.model import GAIT

    name, low, high, _ = GAIT[0]
    run = edited(synthetic_run, tmp_path, lambda r: r["strategies"]["S1"]["params"].update({f"gait.{name}": high + 1}))
    line = replay_error(capsys, run, "--strategy", "S1")
    assert f"gait.{name}={high + 1!r}" in line and f"[{low:g}, {high:g}]" in line and "'S1'" in line


def test_a_missing_parameter_is_named(synthetic_run, tmp_path, capsys):
    run = edited(synthetic_run, tmp_path, lambda r: r["strategies"]["S2"]["params"].pop("control.slowdown_distance"))
    line = replay_error(capsys, run, "--strategy", "S2")
    assert "no value for control.slowdown_distance" in line


@pytest.mark.parametrize("key, value, words", [
    ("kick.unused", 2.0, ["kick.unused=2.0", "[0, 1]"]),  # the run's extra_parameters bounds
    ("gait.period", "0.5", ["gait.period='0.5'", "not a finite number"]),
    ("gait.perod", 0.5, ["gait.perod", "not in group 'gait'", "gait.period"]),
])
def test_extra_parameters_strings_and_unknown_names_are_refused(synthetic_run, tmp_path, capsys, key, value, words):
    run = edited(synthetic_run, tmp_path, lambda r: r["strategies"]["S3"]["params"].update({key: value}))
    line = replay_error(capsys, run, "--strategy", "S3")
    assert all(w in line for w in words), line


def test_a_negative_seed_is_refused(synthetic_run, capsys):
    assert "--seed -1" in replay_error(capsys, synthetic_run, "--seed", "-1")


def test_file_names_from_strategy_names_stay_in_the_directory():
    for name in ("x/../../escape", "../up", "a\\b", ".hidden", "S1"):
        safe = safe_name(name)
        assert "/" not in safe and "\\" not in safe and not safe.startswith(".")
    assert safe_name("S1") == "S1"


#: A world of its own in a plugin module: a tiny MuJoCo scene whose "robot" swings a leg by the
#: ``leg.amplitude`` parameter (bounds [0, 1]); the scenario records every body.
TINY_WORLD = '''
import math
import mujoco
import numpy as np
from pgrc.hookspecs import hookimpl
from pgrc.params import Parameter, ParameterGroup
from pgrc.world import Behavior, Frames, Phase, Scenario, Trace

SCENE = """<mujoco><option timestep="0.004"/><worldbody>
  <geom name="floor" type="plane" size="1 1 0.1"/>
  <body name="torso" pos="0 0 0.2"><freejoint/><geom type="box" size="0.1 0.06 0.03" mass="1"/>
    <body name="leg" pos="0.1 0 -0.03"><joint name="hip" type="hinge" axis="0 1 0" damping="0.05"/>
      <geom type="capsule" size="0.01 0.04" pos="0 0 -0.04" mass="0.05"/></body></body>
  <body name="ball" pos="0.5 0 0.042"><freejoint/><geom type="sphere" size="0.042" mass="0.04"/></body>
</worldbody><actuator><position joint="hip" kp="2"/></actuator></mujoco>"""


class Swing(Behavior):
    name, role, world, groups, timeout = "swing", "approach", "tinyreplay", ("leg",), 0.2

    def act(self, data, rng):
        data.ctrl[0] = self.params["leg"]["amplitude"] * math.sin(8 * data.time)


class TinyReplayScenario(Scenario):
    name, world = "tinyreplay", "tinyreplay"

    def scene_xml(self):
        return SCENE

    def run(self, chain, params, rng, record=False):
        model = mujoco.MjModel.from_xml_string(SCENE)
        data = mujoco.MjData(model)
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
        time, xpos, xquat, phases = [], [], [], []
        for behavior in chain:
            behavior.start(data, params, rng)
            phase = Phase(behavior.name, behavior.role, start_time=data.time)
            while data.time < phase.start_time + behavior.timeout - 1e-9:
                behavior.act(data, rng)
                mujoco.mj_step(model, data, nstep=2)
                if record:
                    time.append(data.time)
                    xpos.append(data.xpos.copy())
                    xquat.append(data.xquat.copy())
            phase.end_time, phase.outcome = data.time, "timeout"
            phases.append(phase)
        frames = None
        if record:
            xpos = np.array(xpos)
            frames = Frames(np.array(time), names, xpos, np.array(xquat), {"ball": xpos[:, names.index("ball")]})
        return Trace(phases, sim_time=data.time, frames=frames)


@hookimpl
def pgrc_register_parameter_groups(register):
    register(ParameterGroup("leg", "tinyreplay", (Parameter("amplitude", 0.0, 1.0, 0.5),)))


@hookimpl
def pgrc_register_behaviors(register):
    register(Swing)


@hookimpl
def pgrc_register_scenarios(register):
    register(TinyReplayScenario)
'''


@pytest.fixture
def plugin_run(tmp_path, monkeypatch) -> Path:
    """A run directory of a world that only a plugin module provides, with a best strategy whose
    name is a path out of the directory."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "replay_tiny_world.py").write_text(TINY_WORLD)
    monkeypatch.syspath_prepend(str(tmp_path / "pkg"))
    monkeypatch.delitem(sys.modules, "replay_tiny_world", raising=False)
    run = tmp_path / "runs" / "run"
    run.mkdir(parents=True)
    (run / "results.json").write_text(json.dumps({
        "scenario": "tinyreplay", "status": "ok",
        "best": {"strategy": "../../escape", "fitness": 0.5},
        "strategies": {"../../escape": {"behaviors": ["swing", "swing"], "params": {"leg.amplitude": 0.9}}},
        "config": {"scenario": {"name": "tinyreplay", "options": {}}, "plugins": ["replay_tiny_world"],
                   "extra_parameters": {}},
    }))
    return run


def test_the_plugins_named_by_the_user_are_loaded_and_the_recording_stays_in_the_run_directory(plugin_run):
    from rerun.chunk import RrdReader

    path = replay(plugin_run, seed=1, plugins=["replay_tiny_world"])
    assert path.parent == plugin_run and path.name == f"replay-{safe_name('../../escape')}-seed1.rrd"
    assert sorted(p.name for p in plugin_run.parent.parent.rglob("*.rrd")) == [path.name]
    entities = {c.entity_path for c in RrdReader(path).stream()}
    assert "/world/rollouts/0/0/robot/leg" in entities


def test_replay_imports_no_module_the_run_file_names(plugin_run, capsys):
    line = replay_error(capsys, plugin_run)
    assert "replay_tiny_world" in line and "--plugin replay_tiny_world" in line
    assert "replay_tiny_world" not in sys.modules


def test_without_its_plugins_the_run_cannot_be_replayed_and_says_so(plugin_run, capsys):
    results = json.loads((plugin_run / "results.json").read_text())
    results["config"]["plugins"] = []
    (plugin_run / "results.json").write_text(json.dumps(results))
    line = replay_error(capsys, plugin_run)
    assert "tinyreplay" in line and "unknown scenario" in line


def test_a_plugin_groups_bounds_are_checked(plugin_run, capsys):
    results = json.loads((plugin_run / "results.json").read_text())
    results["strategies"]["../../escape"]["params"]["leg.amplitude"] = -0.5
    (plugin_run / "results.json").write_text(json.dumps(results))
    line = replay_error(capsys, plugin_run, "--plugin", "replay_tiny_world")
    assert "leg.amplitude=-0.5" in line and "[0, 1]" in line
    with pytest.raises(PgrcError, match="leg.amplitude"):
        replay(plugin_run, plugins=["replay_tiny_world"])


# -- the console script on the soccer world (slow tier) ---------------------------------------------


@pytest.mark.slow
def test_pgrc_replay_replays_a_soccer_run_and_refuses_a_list(tmp_path):
    run = tmp_path / "soccer"
    made = subprocess.run(command("pgrc") + ["layers=[1]", "budget.factor=1", "final.repeats=1", "repeats=1",
                                             "rerun=off", "evaluator=serial", "progress=false",
                                             f"hydra.run.dir={run}"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    assert made.returncode == 0, made.stderr
    done = subprocess.run(command("pgrc-replay") + [str(run), "--strategy", "S4", "--seed", "2"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (run / "replay-S4-seed2.rrd").stat().st_size > 0

    (tmp_path / "list.json").write_text(json.dumps([json.loads((run / "results.json").read_text())]))
    bad = subprocess.run(command("pgrc-replay") + [str(tmp_path / "list.json")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    lines = [line for line in bad.stderr.splitlines() if line.strip()]
    assert bad.returncode == 2 and len(lines) == 1 and "JSON list" in lines[0]
    compare = subprocess.run(command("pgrc-compare") + [str(tmp_path / "list.json")], cwd=tmp_path,
                             capture_output=True, text=True, timeout=120)
    lines = [line for line in compare.stderr.splitlines() if line.strip()]
    assert compare.returncode == 2  # not a results.json by name: refused in one line all the same
    assert len(lines) == 1, compare.stderr
