"""A world brings its own defaults (``Scenario.defaults``): its strategies, its terms' weights and any
other run-config key, so ``pgrc scenario=NAME`` runs it with nothing else; a bad ``defaults`` is
refused in one line. The world is tests/plugins/cart_world.py, written from docs/writing-plugins.md."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from conftest import command

PLUGINS = Path(__file__).parent / "plugins"


def _compose(overrides: list[str]) -> dict:
    """The config ``pgrc OVERRIDES`` composes (Hydra's compose API, pgrc's schemas)."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    import pgrc.commands.run

    pgrc.commands.run.register_configs(overrides)
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
        return OmegaConf.to_container(compose("config", overrides=overrides), resolve=True)


def test_a_world_brings_its_strategies_and_weights_and_they_give_way_to_the_users(monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))
    cart = _compose(["plugins=[cart_world]", "scenario=cart"])
    assert cart["strategies"] == {"C1": ["drive", "brake"]}
    assert cart["fitness"]["weights"] == {"reach": 1.0, "still": 0.5}
    # the soccer world's and the synthetic world's are the paper's five
    assert list(_compose([])["strategies"]) == ["S1", "S2", "S3", "S4", "S5"]
    assert list(_compose(["scenario=synthetic"])["strategies"]) == ["S1", "S2", "S3", "S4", "S5"]
    # the user's choice replaces them, or adds to them
    assert _compose(["scenario=synthetic", "strategies=paper", "~strategies",
                     "+strategies.S6=[fast_approach,gradual_reach,head_straight_kick]"])["strategies"] == {
        "S6": ["fast_approach", "gradual_reach", "head_straight_kick"]}
    added = _compose(["plugins=[cart_world]", "scenario=cart", "+strategies.C2=[drive]"])["strategies"]
    assert added == {"C1": ["drive", "brake"], "C2": ["drive"]}
    assert _compose(["plugins=[cart_world]", "scenario=cart", "fitness.weights.still=2"])["fitness"]["weights"] == {
        "reach": 1.0, "still": 2.0}


def test_a_bad_defaults_is_one_line_naming_the_scenario_and_the_key():
    from pgrc.errors import PluginError
    from pgrc.options import world_defaults

    class Bad:
        name, defaults = "bad", {"strategies": "no_such_set"}

    with pytest.raises(PluginError, match=r"^scenario 'bad': defaults.strategies='no_such_set' names no strategy set"):
        world_defaults(Bad)
    Bad.defaults = {"strategies": {"B1": []}}
    with pytest.raises(PluginError, match=r"^scenario 'bad': defaults.strategies=\{'B1': \[\]\} is invalid; give"):
        world_defaults(Bad)
    Bad.defaults = {"scenario": {"options": {}}}
    with pytest.raises(PluginError, match=r"^scenario 'bad': defaults.scenario is not a key a world may set; valid: "
                                          r"algorithm, strategies, fitness"):
        world_defaults(Bad)
    Bad.defaults = {"strategies": "paper", "repeats": 3}
    good = world_defaults(Bad)  # a set's name becomes its chains; any other run-config key passes
    assert list(good["strategies"]) == ["S1", "S2", "S3", "S4", "S5"] and good["repeats"] == 3


def _installed(tmp_path: Path, module: str) -> dict[str, str]:
    """An environment where ``module`` (tests/plugins/) is an installed entry-point plugin, as after
    ``pip install`` of a package declaring it (no plugins=[...] on the command line)."""
    dist = tmp_path / "site" / f"{module}-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[pgrc]\n{module} = {module}\n")
    path = [str(tmp_path / "site"), str(PLUGINS), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p)}


@pytest.mark.slow  # the pgrc console script as a subprocess
def test_pgrc_scenario_NAME_alone_runs_a_new_world(tmp_path):
    proc = subprocess.run(command("pgrc") + ["scenario=cart"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, env=_installed(tmp_path, "cart_world"))
    assert proc.returncode == 0, proc.stderr
    (results,) = tmp_path.glob("outputs/*/*/results.json")
    res = json.loads(results.read_text())
    assert list(res["strategies"]) == ["C1"] and res["config"]["scenario"]["name"] == "cart"
    assert res["config"]["fitness"]["weights"] == {"reach": 1.0, "still": 0.5}
    assert res["strategies"]["C1"]["fitness"] > 0


@pytest.mark.slow  # the pgrc console script as a subprocess
def test_a_plugin_whose_world_has_a_bad_defaults_is_refused_in_one_line(tmp_path):
    proc = subprocess.run(command("pgrc") + ["scenario=cart_typo"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env=_installed(tmp_path, "bad_defaults_world"))
    assert proc.returncode == 2
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("pgrc: error: scenario 'cart_typo': defaults.strategy is not a key a world may set; "
                           "valid: algorithm, strategies, fitness, ") and "extra_parameters" in line
    assert not (tmp_path / "outputs").exists()


def test_a_budget_too_small_to_race_a_sessions_result_is_said_in_one_line_at_the_start(monkeypatch):
    """The demo's 3·k gives a 2+2-parameter world 6 evaluations per session: one iteration, and a
    race that cannot test a challenger, so the session returns its start whatever it learned."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    from cart_world import Cart

    from pgrc.config import BudgetConfig, FitnessConfig, RunConfig
    from pgrc.evaluation.experiment import import_plugins
    from pgrc.learning.planning import make_plan
    from pgrc.options import world_defaults
    from pgrc.plugins import load_registry

    registry = load_registry(import_plugins(["cart_world"]))

    def warnings(factor: float) -> list[str]:
        world = world_defaults(Cart)
        cfg = RunConfig(scenario={"name": "cart", "options": {}}, plugins=["cart_world"], repeats=1,
                        budget=BudgetConfig(factor=factor), strategies=world["strategies"],
                        fitness=FitnessConfig(**world["fitness"]))
        return [m for m in make_plan(cfg, registry).messages if "warning: budget.factor" in m]

    (line,) = warnings(3)
    assert "\n" not in line and "L1.0 (2 parameters): 6 evaluations" in line and "(L1.0, L2.0)" in line
    assert "budget.factor ≥ 8 lets each race" in line
    assert warnings(8) == []
