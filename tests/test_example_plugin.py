"""The example third-party plugin (examples/pgrc-example-plugin) is discovered through its entry
point, lists in ``pgrc-plugins`` and runs inside a strategy given on the command line.

It is not pip-installed: ``conftest.installed_env`` puts the package and a dist-info made from its
own pyproject.toml on the ``PYTHONPATH`` of the subprocesses, which is what a ``pip install``
gives ``importlib.metadata`` (and so pluggy's entry-point loading).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from conftest import command, installed_env

pytestmark = pytest.mark.slow  # pgrc and pgrc-plugins subprocesses with the example package

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pgrc-example-plugin"


@pytest.fixture
def example_env(tmp_path) -> dict[str, str]:
    """Environment in which the example plugin is 'installed' (entry point and importable module)."""
    return installed_env(EXAMPLE, tmp_path)


def test_example_behavior_runs_in_a_command_line_strategy(tmp_path, example_env):
    run_dir = tmp_path / "run"
    proc = subprocess.run(
        command("pgrc") + ["scenario=synthetic", "evaluator=serial", "rerun=off", "+strategies.S6=[careful_approach,gradual_reach,head_straight_kick]",
                           "budget.factor=2", "final.repeats=1", "progress=false", f"hydra.run.dir={run_dir}"],
        cwd=tmp_path, env=example_env, capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    results = json.loads((run_dir / "results.json").read_text())
    s6 = results["strategies"]["S6"]
    assert s6["behaviors"] == ["careful_approach", "gradual_reach", "head_straight_kick"]
    assert math.isfinite(s6["fitness"]) and s6["fitness"] > 0


def test_example_plugin_is_listed_with_its_distribution(tmp_path, example_env):
    proc = subprocess.run(command("pgrc-plugins") + ["--world", "synthetic", "--json"], cwd=tmp_path,
                          env=example_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    careful = [b for b in data["behaviors"] if b["name"] == "careful_approach"]
    assert careful == [{"world": "synthetic", "name": "careful_approach", "role": "approach", "groups": ["gait"],
                        "plugin": "careful", "doc": "slower, lower-stride approach (example plugin; synthetic world)"}]
    assert {"name": "careful", "module": "pgrc_example.careful",
            "distribution": "pgrc-example-plugin 0.1.0"} in data["plugins"]

    table = subprocess.run(command("pgrc-plugins"), cwd=tmp_path, env=example_env, capture_output=True,
                           text=True, timeout=60)
    assert table.returncode == 0, table.stderr
    assert "careful_approach" in table.stdout


def test_a_plugin_strategy_is_selectable_by_name(tmp_path, example_env):
    """A strategy registered by a plugin is a config option: alone, or added to the paper's."""
    for choice, expected in (("strategies=careful", {"careful"}),
                             ("strategies=[paper,careful]", {"S1", "S2", "S3", "S4", "S5", "careful"})):
        run_dir = tmp_path / choice.replace("=", "_").replace("[", "").replace("]", "").replace(",", "_")
        proc = subprocess.run(
            command("pgrc") + ["scenario=synthetic", "evaluator=serial", "rerun=off", choice, "budget.factor=2",
                               "final.repeats=1", "progress=false", f"hydra.run.dir={run_dir}"],
            cwd=tmp_path, env=example_env, capture_output=True, text=True, timeout=120,
        )
        assert proc.returncode == 0, proc.stderr
        results = json.loads((run_dir / "results.json").read_text())
        assert set(results["strategies"]) == expected
        assert results["strategies"]["careful"]["behaviors"] == ["careful_approach", "gradual_reach", "head_straight_kick"]
