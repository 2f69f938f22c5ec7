"""What the end-of-session race costs, and how it is made to fit an expensive evaluator:
selection.budget (a cap per session) and selection.reuse (the start's evaluation counted)."""

import json

import pytest

from conftest import PAPER, hydra_run
from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, FinalConfig, RunConfig, SelectionConfig, validate
from pgrc.errors import ConfigError
from pgrc.runs.progress import _costs


def small(tmp_path, name, **selection):
    cfg = RunConfig(algorithm=AlgorithmConfig(name="pg"), strategies={"S4": PAPER["S4"]}, progress=False,
                    budget=BudgetConfig(factor=3), final=FinalConfig(repeats=2), layers=[3],
                    selection=SelectionConfig(**selection))
    return run(cfg, tmp_path / name), tmp_path / name


def races(run_dir):
    return [json.loads(line) for line in (run_dir / "evaluations.jsonl").read_text().splitlines()
            if json.loads(line)["role"] == "race"]


def test_the_race_budget_caps_what_each_session_races_and_the_run_says_what_it_cost(tmp_path):
    free, d_free = small(tmp_path, "free")
    capped, d_capped = small(tmp_path, "capped", budget=8)
    layer = capped["strategies"]["S4"]["layers"]["3"]
    assert layer["race_cost"]["evaluations"] == len(races(d_capped)) <= 8 < len(races(d_free))
    assert capped["race"] == {"evaluations": len(races(d_capped)), "experiments": 2 * len(races(d_capped)),
                              "reused": 0}
    assert layer["evaluations"] <= layer["budget"] and free["race"]["evaluations"] == len(races(d_free))
    line = _costs(capped)
    assert f"the races {capped['race']['evaluations']} evaluations ({capped['race']['experiments']} experiments)" in line


def test_reuse_counts_the_starts_evaluation_instead_of_repeating_it(tmp_path):
    # selection.race=all, as experiment=robot races (its 12 evaluations are too few to screen and confirm)
    plain, d_plain = small(tmp_path, "plain", budget=9, race="all")
    reused, d_reused = small(tmp_path, "reused", budget=9, reuse=True, race="all")
    race = {c["candidate"]: c for c in reused["strategies"]["S4"]["layers"]["3"]["race"]}
    incumbent = race["start"]  # layers=[3]: the session's start is the chain's start ⁰X
    assert incumbent["reused"] == 1 and all(c["reused"] == 0 for n, c in race.items() if n != "start")
    # every candidate has as many evaluations in the race, the incumbent one fewer made for it
    total = {n: c["evaluations"] + c["reused"] for n, c in race.items()}
    assert len(set(total.values())) == 1 and incumbent["evaluations"] == total["start"] - 1
    assert reused["race"]["reused"] == 1 and "reused 1 earlier" in _costs(reused)
    assert plain["race"]["reused"] == 0


@pytest.mark.parametrize("key, value", [("budget", 1), ("budget", 2.5), ("budget", "many"), ("reuse", 1),
                                        ("reuse", "yes")])
def test_bad_race_options_are_refused_in_one_line(key, value):
    with pytest.raises(ConfigError, match=f"selection.{key}=") as err:
        validate(RunConfig(selection=SelectionConfig(**{key: value})))
    assert "\n" not in str(err.value)


def test_a_bad_race_budget_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(ConfigError, match=r"selection.budget=1 is invalid"):
        hydra_run(tmp_path / "r", ["scenario=synthetic", "selection.budget=1", "progress=false"])
    assert not [p for p in (tmp_path / "r").iterdir() if p.name != ".hydra"]


def test_the_robot_preset_caps_its_race_reuses_the_start_and_has_no_common_random_numbers():
    from hydra import compose, initialize_config_module

    import pgrc.commands.run

    pgrc.commands.run.register_configs()
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
        cfg = compose("config", overrides=["experiment=robot"])
    assert (cfg.selection.budget, cfg.selection.reuse, cfg.common_random_numbers) == (12, True, False)
