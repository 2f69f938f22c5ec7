"""The soccer example plugin (examples/pgrc-soccer-kick): a new head kick with its own parameter
group, found through its entry point, listed by ``pgrc-plugins`` and learned alone with the command
docs/writing-plugins.md gives, on the real MuJoCo world.

Not pip-installed: ``conftest.installed_env`` puts the package and a dist-info made from its own
pyproject.toml on the subprocesses' ``PYTHONPATH`` (what a ``pip install`` gives pluggy).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from conftest import command, installed_env

pytestmark = pytest.mark.slow  # the soccer example plugin: subprocesses, MuJoCo soccer physics

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pgrc-soccer-kick"
CHAIN = ["fast_approach", "rotational_carry", "head_dive_kick"]  # the plugin's strategy dive
BY_HAND = ["aligning_approach", "gradual_reach", "head_dive_kick"]  # docs/writing-plugins.md's chain by hand
DIVE = ["dive.crouch", "dive.rear", "dive.drop", "dive.nose"]


@pytest.fixture
def example_env(tmp_path) -> dict[str, str]:
    return installed_env(EXAMPLE, tmp_path)


@pytest.mark.parametrize("strategies, name, chain", [
    (["strategies=dive"], "dive", CHAIN),  # the plugin's own strategy, by name
    (["~strategies", f"+strategies.S6=[{','.join(BY_HAND)}]"], "S6", BY_HAND),  # a chain given on the command line
])
def test_learning_only_the_example_kicks_strategy_on_the_soccer_world(tmp_path, example_env, strategies, name, chain):
    """The documented commands (docs/writing-plugins.md), with a tiny budget (one experiment an evaluation): the plugin's strategy
    alone, its dive group learned at layer 3, every kick reporting its KickReport (the docs' test
    composes them: tests/test_documented_commands.py)."""
    run_dir = tmp_path / "run"
    proc = subprocess.run(
        command("pgrc") + strategies + ["budget.factor=1.2", "final.repeats=1", "repeats=1", "evaluator=serial", "rerun=off",
                           "progress=false", f"hydra.run.dir={run_dir}"],
        cwd=tmp_path, env=example_env, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    results = json.loads((run_dir / "results.json").read_text())
    assert list(results["strategies"]) == [name]
    s6 = results["strategies"][name]
    assert s6["behaviors"] == chain
    assert set(DIVE) <= set(s6["params"])
    assert math.isfinite(s6["fitness"]) and s6["fitness"] > 0
    records = [json.loads(line) for line in (run_dir / "evaluations.jsonl").read_text().splitlines()]
    kicks = [r for r in records if r["layer"] == 3]
    assert kicks and all(r["status"] == "ok" for r in kicks), [r["error"] for r in kicks if r["status"] != "ok"]
    assert all(0.0 <= r["terms"]["kick"] <= 1.0 for r in kicks)
    init = kicks[0]["params"]
    assert any(r["params"][p] != init[p] for r in kicks if r["role"] == "policy" for p in DIVE)  # the dive group is searched
    # experiments whose kick played (a control that timed out or a fall skips it: no kick summary)
    strikes = [e["summary"]["head_strike"] for r in kicks for e in r["experiments"] if "head_strike" in e["summary"]]
    assert strikes and sum(strikes) >= len(strikes) // 2, strikes  # a head kick: the head strikes in most kicks


def test_example_kick_and_group_are_listed_with_their_plugin(tmp_path, example_env):
    proc = subprocess.run(command("pgrc-plugins") + ["--world", "soccer", "--json"], cwd=tmp_path,
                          env=example_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    kick = [b for b in data["behaviors"] if b["name"] == "head_dive_kick"]
    assert kick == [{"world": "soccer", "name": "head_dive_kick", "role": "kick", "groups": ["dive"],
                     "plugin": "dive_kick", "doc": "crouch, rear up and dive onto the ball with the head (example plugin)"}]
    assert {"name": "dive_kick", "module": "pgrc_soccer_kick.dive", "distribution": "pgrc-soccer-kick 0.1.0"} in data["plugins"]
