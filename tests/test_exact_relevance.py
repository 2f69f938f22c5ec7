"""PG-RC's exact relevance (pgrc/learning/exact.py): what no experiment reads, what under common random
numbers changes no experiment, and the frozen set that travels with start.from=RUN_DIR."""

import json
import pickle
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import PAPER, hydra_run
from pgrc.learning import exact
from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, FinalConfig, RunConfig, ScenarioConfig
from pgrc.errors import ConfigError
from pgrc.evaluation.experiment import ReadRecorder, recorded_groups
from pgrc.optimizers.pg_rc import PGRC

sys.path.insert(0, str(Path(__file__).parent / "plugins"))  # gated_world


def gated(tmp_path, name="run", factor=40, **kw):
    alg = kw.pop("algorithm", AlgorithmConfig(name="pgrc"))
    cfg = RunConfig(algorithm=alg, scenario=ScenarioConfig("gated"), strategies={"G1": ["press"]},
                    plugins=["gated_world"], seed=0, progress=False, budget=BudgetConfig(factor=factor),
                    final=FinalConfig(repeats=2), **kw)
    return run(cfg, tmp_path / name), tmp_path / name


def journal(run_dir, name="evaluations.jsonl"):
    return [json.loads(line) for line in (run_dir / name).read_text().splitlines()]


def test_the_read_recorder_notes_values_read_not_names_asked():
    groups, read = recorded_groups({"kick.a": 1.0, "kick.b": 2.0, "gait.c": 3.0})
    kick = groups["kick"]
    assert list(kick) == ["a", "b"] and "b" in kick and len(kick) == 2 and not read
    assert kick["a"] == 1.0 and kick.get("zz") is None and read == {"kick.a"}
    assert dict(groups["gait"]) == {"c": 3.0} and read == {"kick.a", "gait.c"}  # a whole copy reads all
    copy = pickle.loads(pickle.dumps(kick))
    assert copy == {"a": 1.0, "b": 2.0} and type(copy) is dict and isinstance(kick, ReadRecorder)


def test_a_parameter_no_experiment_reads_is_frozen_before_the_first_iteration(tmp_path):
    res, d = gated(tmp_path)
    layer = res["strategies"]["G1"]["layers"]["1"]
    assert layer["frozen_by"]["lever.c"] == "unread"
    first = journal(d, "iterations.jsonl")[0]
    assert "lever.c" not in first["active"] and "lever.c" in first["frozen"]
    policies = [e for e in journal(d) if e["role"] == "policy"]
    assert policies and all(e["params"]["lever.c"] == 0.5 for e in policies)  # never perturbed
    assert all(x.get("unread") == ["lever.c"] or x.get("unread") == ["lever.b", "lever.c"] or "unread" in x
               for e in journal(d) for x in e["experiments"])


def test_a_read_parameter_without_effect_is_frozen_by_a_probe_and_readmitted_once_in_effect(tmp_path):
    res, d = gated(tmp_path)
    layer = res["strategies"]["G1"]["layers"]["1"]
    records = journal(d)
    probes = [e for e in records if e["role"] == "probe"]
    # at the start a = 0.3: b is read but has no effect; one probe each for a and b
    assert [sorted(k for k in e["params"] if e["params"][k] != records[0]["params"][k]) for e in probes[:2]] \
        == [["lever.a"], ["lever.b"]]
    iterations = journal(d, "iterations.jsonl")
    assert "lever.b" not in iterations[0]["active"]
    # PG moves a past the gate (0.6); a re-check finds b in effect and PG learns it again
    back = next(i for i, r in enumerate(iterations) if "lever.b" in r["active"])
    assert iterations[back - 1]["center"]["lever.a"] > 0.6
    assert any(r["center"]["lever.b"] != 0.6 for r in iterations[back:])
    # probes are evaluations of the session: journaled with their own role, counted in its budget
    assert layer["probes"] == len(probes) and layer["evaluations"] == len(records) <= layer["budget"]
    assert len(probes) <= 0.1 * layer["budget"]
    center0 = records[0]
    assert all(p["experiments"][r]["seed"] == center0["experiments"][r]["seed"] for p in probes[:2] for r in (0, 1))


def test_without_common_random_numbers_nothing_is_probed_but_unread_parameters_are_frozen(tmp_path):
    res, d = gated(tmp_path, common_random_numbers=False)
    assert not [e for e in journal(d) if e["role"] == "probe"]
    frozen_by = res["strategies"]["G1"]["layers"]["1"]["frozen_by"]
    assert frozen_by.get("lever.c") == "unread" and "inert" not in frozen_by.values()


@pytest.mark.parametrize("alg, expected", [
    (AlgorithmConfig(name="pg"), {}),
    (AlgorithmConfig(name="pgrc", relevance_rule="paper", relevance_warmup=0), None),
    (AlgorithmConfig(name="pgrc", relevance_unread=False, relevance_inert=False), None),
])
def test_pg_the_papers_rule_and_exactness_off_freeze_nothing_exactly(tmp_path, alg, expected):
    res, d = gated(tmp_path, factor=10, algorithm=alg)
    layer = res["strategies"]["G1"]["layers"]["1"]
    assert layer["probes"] == 0 and not [e for e in journal(d) if e["role"] == "probe"]
    assert not {"unread", "inert"} & set(layer["frozen_by"].values())
    if expected is not None:
        assert layer["frozen_by"] == expected


def test_a_session_started_from_a_run_starts_with_its_frozen_set_and_says_so(tmp_path):
    cfg = dict(algorithm=AlgorithmConfig(name="pgrc"), strategies={"S4": PAPER["S4"]}, progress=False,
               extra_parameters={"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]},
               budget=BudgetConfig(factor=3), final=FinalConfig(repeats=2), layers=[1, 3])
    cfg["algorithm"]["inert_share"] = 0.5  # a small budget: room to probe every kick parameter
    sim = run(RunConfig(**cfg), tmp_path / "sim")
    sim_frozen = sim["strategies"]["S4"]["layers"]["3"]["frozen_by"]
    assert sim_frozen["kick.unused"] == "unread" and "inert" in sim_frozen.values()
    robot = run(RunConfig(**{**cfg, "layers": [3]}, common_random_numbers=False,
                          start={"from_": str(tmp_path / "sim")}), tmp_path / "robot")
    frozen = robot["strategies"]["S4"]["layers"]["3"]["frozen_by"]
    for name, why in sim_frozen.items():
        if why in ("unread", "inert"):
            assert frozen[name] == f"start.from {tmp_path / 'sim'} ({why})"
    every = {n: w for layer in sim["strategies"]["S4"]["layers"].values() for n, w in layer["frozen_by"].items()}
    assert robot["start"]["source"]["frozen"] == every  # layer 1's too (not learned here)
    hard = [n for n, why in sim_frozen.items() if why in ("unread", "inert")]
    start = robot["start"]["values"]
    assert all(e["params"][n] == pytest.approx(start[n]) for e in journal(tmp_path / "robot")
               if e["layer"] == 3 for n in hard)  # never perturbed nor stepped on the "robot"


def test_group_testing_costs_a_fraction_of_a_probe_per_inert_parameter_where_most_are_inert():
    n, effective = 32, {3, 17, 30}
    f = lambda x: sum(x[j] ** 2 for j in effective)  # noqa: E731 (the others have no effect)
    prevalence = exact.Prevalence(tested=40, inert=38)  # the run found most parameters inert so far
    ex = exact.Exactness([f"g.p{j}" for j in range(n)], np.ones(n, bool), frozenset({"inert"}), 100, 0,
                         np.random.default_rng(0), prevalence)
    center, eps, frozen = np.full(n, 0.5), np.full(n, 0.1), set()
    while probes := ex.plan(center, eps, np.ones(n, bool), 0, 100):
        for p in probes:
            frozen |= set(ex.result(p, f(p.x) == f(center))[0])
    assert frozen == set(range(n)) - effective
    assert ex.probes < 0.65 * len(frozen)  # one probe per parameter: 32


@pytest.mark.parametrize("kwargs, key", [
    ({"inert_share": 0.0}, "algorithm.inert_share"),
    ({"inert_share": 0.9}, "algorithm.inert_share"),
    ({"inert_recheck": -1}, "algorithm.inert_recheck"),
    ({"inert_recheck": 1.5}, "algorithm.inert_recheck"),
    ({"relevance_inert": "yes"}, "algorithm.relevance_inert"),
    ({"relevance_unread": 1}, "algorithm.relevance_unread"),
    ({"relevance_transfer": None}, "algorithm.relevance_transfer"),
])
def test_bad_exact_relevance_options_fail_naming_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        PGRC(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(0), **kwargs)


def test_a_bad_exact_relevance_option_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(ConfigError, match=r"algorithm.inert_share=2\.0 is invalid") as err:
        hydra_run(tmp_path / "r", ["scenario=synthetic", "algorithm.inert_share=2.0", "progress=false"])
    assert "\n" not in str(err.value)
    assert not [p for p in (tmp_path / "r").iterdir() if p.name != ".hydra"]


def test_the_manual_evaluator_is_never_probed():
    from pgrc.evaluation.manual import ManualEvaluator

    assert ManualEvaluator.replays_seeds is False
