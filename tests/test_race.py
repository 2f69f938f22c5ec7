"""The race's decision rule (pgrc.learning.race) and its use by a session (the synthetic world)."""

from __future__ import annotations

import numpy as np
import pytest

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, FinalConfig, RunConfig, ScenarioConfig, SelectionConfig
from pgrc.presets import strategies
from pgrc.learning.race import decide, t_quantile


def test_t_quantile_matches_student_tables():
    for df, p, ref in [(3, 0.975, 3.182), (10, 0.95, 1.812), (12, 0.9875, 2.560), (95, 0.99, 2.366)]:
        assert abs(t_quantile(p, df) - ref) < 0.03


def _paired(rng, means, n, sd=0.3, common=0.5):
    seed_effect = rng.normal(0, common, n)  # what the shared seed does to every candidate
    return [m + seed_effect + rng.normal(0, sd, n) for m in means]


def test_challengers_no_better_than_the_incumbent_rarely_replace_it():
    rng = np.random.default_rng(0)
    replaced = sum(decide(_paired(rng, [1.0, 1.0, 1.0, 1.0, 1.0], 8), 0.95).chosen != 0 for _ in range(400))
    assert replaced <= 0.05 * 400 * 1.5  # the test's level (Bonferroni over the 4 challengers), with slack for 400 draws
    best_mean = sum(decide(_paired(rng, [1.0] * 5, 8), 0.0).chosen != 0 for _ in range(400))
    assert best_mean > 0.6 * 400  # the best mean alone is fooled most of the time


def test_a_clearly_better_challenger_wins_and_the_best_of_those_passing():
    rng = np.random.default_rng(1)
    v = decide(_paired(rng, [1.0, 1.05, 1.6, 1.9], 12), 0.95)
    assert v.tested and v.chosen == 3
    assert v.lower_bounds[3] > 0 and v.advantages[0] == 0.0


def test_too_few_experiments_to_test_keep_the_incumbent_unless_the_test_is_off():
    v = decide([np.array([1.0]), np.array([2.0])], 0.95)
    assert not v.tested and v.chosen == 0
    assert decide([np.array([1.0]), np.array([2.0])], 0.0).chosen == 1


def _s1_run(tmp_path, layers=None, **selection):
    cfg = RunConfig(algorithm=AlgorithmConfig("pg"), scenario=ScenarioConfig("synthetic", {}),
                    strategies={"S1": strategies("paper")["S1"]}, seed=4, progress=False, layers=layers,
                    budget=BudgetConfig(factor=3), final=FinalConfig(repeats=2), sinks=["journal"],
                    selection=SelectionConfig(confidence=0.95, **selection))
    return run(cfg, tmp_path)["strategies"]["S1"]["layers"]


def _one_chosen_with_evidence(race):
    chosen = [c for c in race if c["chosen"]]
    assert len(chosen) == 1
    c = chosen[0]
    assert c is race[0] or (c["lower_bound"] is not None and c["lower_bound"] > 0)
    return c


def test_the_last_session_of_a_chain_races_the_chain_start_as_its_incumbent_when_asked(tmp_path):
    layers = _s1_run(tmp_path, incumbent="chain_start", race="all", handover=False)
    assert layers["1"]["race"][0]["candidate"] == "start"
    last = layers["3"]["race"]
    assert last[0]["candidate"] == "chain start" and [c["candidate"] for c in last][1] == "start"
    for k in ("1", "2", "3"):
        _one_chosen_with_evidence(layers[k]["race"])


def test_a_chain_keeps_what_its_lower_layers_learned_unless_the_chain_start_is_shown_better(tmp_path):
    """The default: a chain's last session races against its own start (what layers 1-2 handed it,
    judged on the whole chain by their races), ⁰X a challenger; with the hand-over on, the hand-over
    compares the two instead."""
    layers = _s1_run(tmp_path)
    last = layers["3"]
    names = [c["candidate"] for c in last["race"]]
    assert names[0] == "start" and "handover" not in last
    assert "chain start" in names or last["race"][0]["params"] == _s1_run(tmp_path / "x0", layers=[3])["3"]["race"][0]["params"]
    handed = _s1_run(tmp_path / "handover", handover=True)["3"]
    assert handed["handover"]["kept"] in ("start", "chain start")
    assert "chain start" not in [c["candidate"] for c in handed["race"]]  # the hand-over compared them already
    for k in ("1", "2", "3"):
        _one_chosen_with_evidence(layers[k]["race"])


def test_the_confirming_race_screens_every_candidate_and_confirms_one_on_seeds_of_its_own(tmp_path):
    race = _s1_run(tmp_path)["3"]["race"]
    assert len(race) >= 3 and all("screen_fitness" in c for c in race)
    confirmed = [c for c in race if c["confirmed"]]
    assert len(confirmed) == 2 and confirmed[0] is race[0]  # the incumbent and the leader of the screening
    leader = confirmed[1]
    assert leader["screen_fitness"] == max(c["screen_fitness"] for c in race[1:])
    assert leader["evaluations"] > 3 and leader["lower_bound"] is not None
    chosen = _one_chosen_with_evidence(race)
    assert chosen["confirmed"]


def test_confirming_the_leader_alone_finds_a_real_gain_more_often_than_racing_all_at_the_same_cost():
    """The two races on the same draws: 5 candidates, one +0.5 sd better, a reserve of 45
    evaluations — all: 9 each, Bonferroni over 4; confirm: 3 each, then the leader and the incumbent
    15 more each on their own seeds. (experiments/bench_race_power.py measures it across gains.)"""
    rng = np.random.default_rng(3)
    found = {"all": 0, "confirm": 0}
    wrong = {"all": 0, "confirm": 0}
    for _ in range(300):
        for means, tally in (([1.0, 1.0, 1.0, 1.0, 1.5], found), ([1.0] * 5, wrong)):
            draws = _paired(rng, means, 24, sd=1.0)
            tally["all"] += decide([d[:9] for d in draws], 0.95).chosen != 0
            leader = 1 + int(np.argmax([d[:3].mean() for d in draws[1:]]))
            tally["confirm"] += decide([draws[0][9:24], draws[leader][9:24]], 0.95).chosen != 0
    assert found["confirm"] > 1.3 * found["all"]
    assert wrong["confirm"] <= 0.05 * 300 * 1.6 and wrong["all"] <= 0.05 * 300 * 1.6


def test_fresh_seeds_lay_out_every_comparison_seed_by_seed_and_split_it_back():
    from pgrc.learning.race import FreshSeeds

    fs = FreshSeeds()
    fs.add("a", ["x0", "x1"], [2, 2])
    fs.add("b", ["y0", "y1", "y2"], [1, 3, 0])  # y2 reuses all its evaluations: nothing new
    assert [(k, c, e) for k, c, e, _ in fs.items] == [
        ("a", 0, 0), ("a", 1, 0), ("a", 0, 1), ("a", 1, 1),  # every point's e-th evaluation, then the next
        ("b", 0, 0), ("b", 1, 0), ("b", 1, 1), ("b", 1, 2)]
    results = [f"{x}@{e}" for _, _, e, x in fs.items]
    assert fs.split(results) == {"a": [["x0@0", "x0@1"], ["x1@0", "x1@1"]], "b": [["y0@0"], ["y1@0", "y1@1", "y1@2"]]}


@pytest.mark.parametrize("key, value, valid", [("race", "fast", "confirm"), ("screen", 0, "[1, 100]"),
                                               ("screen", 2.5, "integer"), ("lookahead", "maybe", "true or false"),
                                               ("incumbent", "origin", "chain_start")])
def test_the_races_new_options_refuse_bad_values_in_one_line(key, value, valid):
    from pgrc.config import validate
    from pgrc.errors import ConfigError

    with pytest.raises(ConfigError, match=f"selection.{key}=") as err:
        validate(RunConfig(selection=SelectionConfig(**{key: value})))
    assert "\n" not in str(err.value) and valid in str(err.value)


def test_a_bad_whole_chain_value_is_one_line(tmp_path):
    from pgrc.config import FitnessConfig, validate
    from pgrc.errors import ConfigError

    with pytest.raises(ConfigError, match="fitness.whole_chain=") as err:
        validate(RunConfig(fitness=FitnessConfig(whole_chain="maybe")))
    assert "\n" not in str(err.value) and "true or false" in str(err.value)


def test_a_bad_race_option_on_the_command_line_is_one_line_before_anything_is_written(tmp_path):
    import subprocess

    from conftest import command

    run_dir = tmp_path / "r"
    proc = subprocess.run(command("pgrc") + ["scenario=synthetic", "rerun=off", "selection.race=fast",
                                             f"hydra.run.dir={run_dir}"], capture_output=True, text=True, cwd=tmp_path)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "selection.race=" in lines[0] and "fast" in lines[0], proc.stderr
    assert not run_dir.exists()
