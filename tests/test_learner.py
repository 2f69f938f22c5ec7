"""The layered learner on the synthetic world: sessions, budgets, contiguity, faults, seeds."""

import json
import math

import numpy as np
import pytest

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, FinalConfig, RunConfig
from pgrc.errors import ConfigError, PgrcError
from pgrc.hookspecs import hookimpl
from pgrc.runs.journal import read_jsonl
from pgrc.learning.layers import plan_layers
from pgrc.plugins import load_registry

from conftest import PAPER, UNUSED

PGRC = AlgorithmConfig(name="pgrc", relevance_threshold=0.03, forgetting=0.8, contiguity_threshold=0.75,
                       relevance_rule="paper")  # the paper's rule: what these tests pin


def config(**kw):
    base = dict(algorithm=PGRC, strategies=PAPER, extra_parameters=UNUSED, progress=False,
                final=FinalConfig(repeats=2))
    base.update(kw)
    return RunConfig(**base)


def test_paper_strategies_give_two_three_and_five_sessions(registry):
    groups = {b: registry.behavior(b, "synthetic").groups for c in PAPER.values() for b in c}
    layers = plan_layers(PAPER, groups)
    assert [len(l.sessions) for l in layers] == [2, 3, 5]
    l1 = {s.id: s.strategies for s in layers[0].sessions}
    assert l1 == {"L1.0": ["S1", "S2", "S3"], "L1.1": ["S4", "S5"]}
    assert [s.learn_groups for s in layers[2].sessions] == [["kick"]] * 5


@pytest.mark.parametrize("algorithm", ["pg", "pgrc"])
def test_no_session_spends_more_than_its_budget(tmp_path, algorithm):
    alg = PGRC if algorithm == "pgrc" else AlgorithmConfig(name="pg")
    res = run(config(algorithm=alg), tmp_path)
    evals = read_jsonl(tmp_path / "evaluations.jsonl")
    used = {}
    for e in evals:
        used[e["session"]] = used.get(e["session"], 0) + 1
    budgets = {}
    for s in res["strategies"].values():
        for layer in s["layers"].values():
            budgets[layer["session"]] = layer["budget"]
    assert budgets == {**{f"L1.{i}": 110 for i in range(2)}, **{f"L2.{i}": 40 for i in range(3)},
                       **{f"L3.{i}": 240 for i in range(5)}}  # 10·k: 11, 4, 23 + the 24th
    assert set(used) == set(budgets)
    assert all(used[s] <= budgets[s] for s in used)
    assert res["evaluations"] == len(evals) == sum(used.values())
    if algorithm == "pg":  # PG never converges early: it spends nearly all of it
        assert all(budgets[s] - used[s] <= 18 for s in used)


def test_journal_records_follow_the_contract(tmp_path):
    res = run(config(), tmp_path)
    e = read_jsonl(tmp_path / "evaluations.jsonl")[0]
    assert set(e) >= {"index", "layer", "session", "strategies", "iteration", "role", "params", "fitness",
                      "terms", "experiments", "status", "error"}
    assert set(e["experiments"][0]) >= {"seed", "fitness", "terms", "sim_time", "wall_time", "status"}
    it = read_jsonl(tmp_path / "iterations.jsonl")[0]
    assert set(it) >= {"layer", "session", "iteration", "center", "center_fitness", "gradient", "relevance",
                       "active", "frozen", "cluster", "evaluations_used"}
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["best"]["strategy"] in PAPER and saved["best"]["fitness"] == res["best"]["fitness"]
    assert (tmp_path / "learning_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(saved["strategies"]["S1"]["layers"]) == {"1", "2", "3"}
    assert "kick.unused" in saved["ground_truth"]["no_effect"]
    assert {e["role"] for e in read_jsonl(tmp_path / "evaluations.jsonl")} == {"policy", "center", "contiguity", "race"}


def test_learning_improves_on_the_start_point(tmp_path):
    res = run(config(algorithm=AlgorithmConfig(name="pg")), tmp_path)
    for name, s in res["strategies"].items():  # the result and its start ⁰X on the same fresh seeds
        assert s["fitness"] > s["start_fitness"] + 0.5 and not s["worse_than_start"]
    best = res["best"]
    assert best["fitness"] > 0.9 * res["ground_truth"]["strategies"][best["strategy"]]["fitness"]


def test_best_point_of_a_session_seeds_the_next_layer(tmp_path):
    res = run(config(), tmp_path)
    evals = read_jsonl(tmp_path / "evaluations.jsonl")
    race = res["strategies"]["S1"]["layers"]["1"]["race"]  # L1.0 raced its candidates on fresh seeds
    chosen = next(c for c in race if c["chosen"])  # which one wins: tests/test_race.py
    l1_best = {"params": chosen["params"]}
    l2_start = next(e for e in evals if e["session"] == "L2.0" and e["role"] == "center")
    gait = {k: v for k, v in l1_best["params"].items() if k.startswith("gait.")}
    assert {k: l2_start["params"][k] for k in gait} == gait


def test_different_seeds_give_different_runs(tmp_path):
    a = run(config(seed=1, budget=BudgetConfig(factor=2)), tmp_path / "a")
    b = run(config(seed=2, budget=BudgetConfig(factor=2)), tmp_path / "b")
    assert a["best"]["fitness"] != b["best"]["fitness"]


def test_final_candidates_re_evaluates_the_best_centers_and_keeps_the_best_mean(tmp_path):
    one = run(config(seed=3, budget=BudgetConfig(factor=3), final=FinalConfig(repeats=3)), tmp_path / "one")
    three = run(config(seed=3, budget=BudgetConfig(factor=3), final=FinalConfig(repeats=3, candidates=3)),
                tmp_path / "three")
    for name, entry in three["strategies"].items():
        cands = entry["reevaluation"]["candidates"]
        assert 1 <= len(cands) <= 3 and sum(c["chosen"] for c in cands) == 1
        chosen = next(c for c in cands if c["chosen"])
        assert chosen["fitness"] == max(c["fitness"] for c in cands) == entry["fitness"]
        assert entry["params"] == chosen["params"]
        assert len({tuple(sorted(c["params"].items())) for c in cands}) == len(cands)  # distinct points
        # the first candidate is the single best center: re-evaluated on the same seeds as with 1
        assert cands[0]["params"] == one["strategies"][name]["params"]
        assert cands[0]["fitness"] == one["strategies"][name]["fitness"]
        assert entry["fitness"] >= one["strategies"][name]["fitness"]
    assert "candidates" not in one["strategies"]["S1"]["reevaluation"]


def test_final_candidates_below_one_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="final.candidates"):
        run(config(final=FinalConfig(candidates=0)), tmp_path)


# -- contiguity ------------------------------------------------------------------------------


def _session(id, center, mask, room=10):
    """What ``contiguity.trials`` reads of a session: its id, learned mask, center and budget left."""
    from types import SimpleNamespace

    return SimpleNamespace(plan=SimpleNamespace(id=id), mask=np.array(mask, bool), budget=room, reserve=0, used=0,
                           optimizer=SimpleNamespace(center=np.array(center, float)))


def test_contiguity_tries_a_near_sessions_learned_values_on_the_sessions_own_inherited_ones():
    from pgrc.learning import contiguity

    # the layer learns parameter 0 (in A) and 1 (in B); parameter 2 is inherited from earlier layers
    a = _session("A", [0.50, 0.40, 0.9], [1, 0, 0])
    b = _session("B", [0.55, 0.45, 0.1], [0, 1, 0])
    far = _session("C", [0.0, 1.0, 0.5], [1, 0, 0])
    clusters, points = contiguity.trials([a, b, far], threshold=0.75)
    assert clusters == {"A": ["B"], "B": ["A"], "C": []}  # C = 1/(1 + d) with d ≈ 0.78: not contiguous
    (v1, x1, k1, w1), (v2, x2, k2, w2) = points
    assert (v1.plan.id, w1, k1, v2.plan.id, w2, k2) == ("A", "B", 0, "B", "A", 0)
    assert np.allclose(x1, [0.55, 0.45, 0.9]) and np.allclose(x2, [0.50, 0.40, 0.1])  # own inherited value kept
    none_left = _session("A", [0.50, 0.40, 0.9], [1, 0, 0], room=0)
    assert contiguity.trials([none_left, b], 0.75)[0]["A"] == []  # a trial costs an evaluation of its own


def test_a_session_adopts_only_a_contiguity_trial_that_beats_its_center_and_goes_on_from_it(tmp_path):
    """A run's journal: each iteration's contiguity trials against the center evaluated before them."""
    res = run(config(seed=3, budget=BudgetConfig(factor=4)), tmp_path)  # seed 3 adopts in layers 2 and 3
    evals = read_jsonl(tmp_path / "evaluations.jsonl")
    iterations = read_jsonl(tmp_path / "iterations.jsonl")
    adopted = 0
    for it in iterations:
        mine = [e for e in evals if e["session"] == it["session"] and e["iteration"] == it["iteration"]]
        center = [e for e in mine if e["role"] == "center"]
        trials = [e for e in mine if e["role"] == "contiguity"]
        if not trials:
            assert it["adopted"] is None
            continue
        best = max(trials, key=lambda e: e["fitness"])
        if it["adopted"] is None:
            assert best["fitness"] <= center[-1]["fitness"]
        else:
            adopted += 1
            assert best["fitness"] > center[-1]["fitness"] and it["center_fitness"] == best["fitness"]
            assert all(math.isclose(best["params"][n], v) for n, v in it["center"].items())  # it goes on from there
    assert adopted >= 2 and res["status"] == "ok"


# -- bad input and faults --------------------------------------------------------------------


@pytest.mark.parametrize("kw, key", [
    (dict(budget=BudgetConfig(factor=0)), "budget.factor"),
    (dict(budget=BudgetConfig(factor=-5)), "budget.factor"),
    (dict(strategies={"S1": []}), "strategies.S1"),
    (dict(algorithm=AlgorithmConfig(name="pgrc", relevance_threshold=1.2)), "algorithm.relevance_threshold"),
    (dict(algorithm=AlgorithmConfig(name="pgrc", contiguity_threshold=0.0)), "algorithm.contiguity_threshold"),
    (dict(extra_parameters={"kick": [{"name": "x", "low": 1.0, "high": 0.0, "init": 0.5}]}), "parameter 'x'"),
    (dict(extra_parameters={"kick": [{"name": "x", "low": 0.0, "high": 1.0, "init": 2.0}]}), "init=2.0 outside"),
    (dict(strategies={"S1": ["fast_approach", "kik"]}), "unknown behavior 'kik'"),
])
def test_bad_input_fails_before_any_experiment_with_one_line(tmp_path, kw, key):
    with pytest.raises(PgrcError) as info:
        run(config(**kw), tmp_path)
    assert key in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "evaluations.jsonl").exists()


class Faulty:
    """A plugin for the synthetic world whose kick raises or whose term is NaN, on purpose."""

    from pgrc_plugins.synthetic.scenario import SyntheticBehavior  # noqa: E402  (the real base)

    class Clumsy(SyntheticBehavior):
        name, role, groups = "clumsy_kick", "kick", ("kick",)

        def quality(self, params):
            if params["kick"]["k1_tilt1"] > 0.05:
                raise RuntimeError("servo overload")
            return 0.5

    @staticmethod
    @hookimpl
    def pgrc_register_behaviors(register):
        register(Faulty.Clumsy)


def test_a_raising_behavior_is_recorded_failed_and_the_run_goes_on(tmp_path):
    reg = load_registry([Faulty])
    cfg = config(strategies={"X": ["fast_approach", "gradual_reach", "clumsy_kick"]}, extra_parameters={},
                 algorithm=AlgorithmConfig(name="pg"), budget=BudgetConfig(factor=4))
    cfg.faults.max_failure_rate = 1.0
    res = run(cfg, tmp_path, registry=reg)
    evals = read_jsonl(tmp_path / "evaluations.jsonl")
    failed = [x for e in evals for x in e["experiments"] if x["status"] == "failed"]
    assert failed and all("servo overload" in x["error"] for x in failed)
    assert all(x["fitness"] == cfg.faults.failure_penalty for x in failed)
    assert res["evaluations"] == len(evals) and res["status"] == "ok"


def test_too_many_failures_stop_the_run_and_keep_the_journal(tmp_path):
    reg = load_registry([Faulty])
    cfg = config(strategies={"X": ["fast_approach", "gradual_reach", "clumsy_kick"]}, extra_parameters={},
                 algorithm=AlgorithmConfig(name="pg"), common_random_numbers=False)  # 22 of 404 fail (5.4 %)
    cfg.faults.max_failure_rate = 0.05
    with pytest.raises(PgrcError, match="max_failure_rate"):
        run(cfg, tmp_path, registry=reg)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["status"] == "stopped" and saved["evaluations"] == len(read_jsonl(tmp_path / "evaluations.jsonl"))


class NanTerm:
    """A plugin adding a fitness term that returns NaN for some traces."""

    from pgrc.world import FitnessTerm

    class Broken(FitnessTerm):
        name, world, role = "broken_kick_term", "synthetic", "kick"

        def score(self, trace):
            return float("nan") if trace.phase("kick").data["value"] > 0.45 else 0.1

    @staticmethod
    @hookimpl
    def pgrc_register_fitness_terms(register):
        register(NanTerm.Broken)


def test_a_nan_fitness_is_recorded_failed_with_the_penalty(tmp_path):
    reg = load_registry([NanTerm])
    cfg = config(strategies={"S1": PAPER["S1"]}, extra_parameters={}, algorithm=AlgorithmConfig(name="pg"),
                 budget=BudgetConfig(factor=2))
    cfg.faults.max_failure_rate = 1.0
    cfg.faults.failure_penalty = -1.0
    from pgrc.errors import TooManyFailures

    try:
        res = run(cfg, tmp_path, registry=reg)
    except TooManyFailures:  # the learned point's every final experiment was NaN: the run says so (results.json)
        res = json.loads((tmp_path / "results.json").read_text())
        assert res["status"] == "failed" and "S1" in res["error"] and "broken_kick_term" in res["error"]
    else:
        assert res["status"] == "ok"
    l3 = [x for e in read_jsonl(tmp_path / "evaluations.jsonl") if e["layer"] == 3 for x in e["experiments"]]
    failed = [x for x in l3 if x["status"] == "failed"]
    assert failed and all(("non-finite fitness" in x["error"] or "finite number in [0, 1]" in x["error"]) and "broken_kick_term" in x["error"] for x in failed)
    assert all(x["fitness"] == -1.0 for x in failed)
    assert all(math.isfinite(e["fitness"]) for e in read_jsonl(tmp_path / "evaluations.jsonl"))


def test_an_interrupted_run_keeps_its_journal_and_writes_its_results(tmp_path):
    from pgrc.runs.sinks import Sink

    class CtrlC(Sink):
        def evaluation(self, record, traces):
            if record["index"] == 9:
                raise KeyboardInterrupt  # the user pressed Ctrl-C during the 10th evaluation

    with pytest.raises(KeyboardInterrupt):
        run(config(), tmp_path, extra_sinks=[CtrlC()])
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["status"] == "interrupted" and saved["evaluations"] >= 10
    assert len(read_jsonl(tmp_path / "evaluations.jsonl")) >= 10


# -- the hand-over to a chain's last session (selection.handover) ------------------------------


def _handoff(tmp_path, handover, lookahead=False, whole_chain=False):
    """The handoff world (tests/plugins/handoff_world.py): the first layer's long stride serves the
    approach and spoils the shot, which weighs 4. The first layer's race reads its own term unless
    ``lookahead``."""
    import sys
    from pathlib import Path

    from pgrc.config import FitnessConfig, ScenarioConfig, SelectionConfig

    sys.path.insert(0, str(Path(__file__).parent / "plugins"))
    cfg = RunConfig(scenario=ScenarioConfig("handoff"), strategies={"H": ["stride_walk", "power_shot"]},
                    plugins=["handoff_world"], algorithm=AlgorithmConfig("pg"), seed=0, progress=False,
                    fitness=FitnessConfig(weights={"handoff_shot": 4.0}, whole_chain=whole_chain),
                    budget=BudgetConfig(factor=30),
                    selection=SelectionConfig(handover=handover, handover_evaluations=3, lookahead=lookahead),
                    final=FinalConfig(repeats=4))
    return run(cfg, tmp_path / f"handover-{handover}-lookahead-{lookahead}-whole-{whole_chain}")["strategies"]["H"]


def _returned(layer):
    """The point a layer's session returned: its race's chosen candidate (results.json)."""
    return next(c for c in layer["race"] if c["chosen"])["params"]


def test_handover_starts_the_last_session_from_the_chain_start_when_it_does_better(tmp_path):
    on, off = _handoff(tmp_path, True), _handoff(tmp_path, False)
    h = on["layers"]["2"]["handover"]
    assert _returned(on["layers"]["1"])["legs.stride"] > 0.6  # the first layer learned its long stride ...
    assert h["kept"] == "chain start" and h["chain start"] > h["start"] and h["evaluations"] == 3
    assert on["params"]["legs.stride"] == pytest.approx(0.3)  # ... and the last session went on from ⁰X's
    assert on["fitness"] > off["fitness"] + 0.3  # without the hand-over it learns the shot on the long stride


def test_the_lookahead_race_keeps_a_lower_layer_from_returning_what_spoils_the_next(tmp_path):
    """The default: layer 1's race runs the whole chain, so its long stride, better for its own
    term, is not returned; the last layer learns the shot on ⁰X's stride, with no hand-over."""
    ahead, blind = _handoff(tmp_path, False, lookahead=True), _handoff(tmp_path, False)
    assert _returned(blind["layers"]["1"])["legs.stride"] > 0.6  # without it: the long stride is handed on
    first = ahead["layers"]["1"]
    assert _returned(first)["legs.stride"] < 0.6 and "handover" not in ahead["layers"]["2"]
    assert ahead["fitness"] > blind["fitness"] + 0.3


def test_a_whole_chain_fitness_teaches_the_lower_layer_what_serves_the_next(tmp_path):
    """``fitness.whole_chain``: layer 1 learns the stride on the whole chain's fitness (approach +
    4·shot, the shot at its start power), so it shortens the stride that its own term would lengthen,
    every layer-1 experiment runs the shot too, and the chain keeps the first layer's gain."""
    whole, blind = _handoff(tmp_path, False, whole_chain=True), _handoff(tmp_path, False)
    first = whole["layers"]["1"]
    assert _returned(blind["layers"]["1"])["legs.stride"] > 0.6  # on its own term: the long stride
    assert _returned(first)["legs.stride"] < 0.3 and first["fitness"] > first["start_fitness"]  # 0.3 at ⁰X
    evals = read_jsonl(tmp_path / "handover-False-lookahead-False-whole-True" / "evaluations.jsonl")
    lower = [e for e in evals if e["layer"] == 1]
    assert lower and all(set(e["terms"]) == {"handoff_approach", "handoff_shot"} for e in lower)
    assert all(e["terms"]["handoff_shot"] > 0 for e in lower)  # the shot ran in every one of them
    assert whole["params"]["legs.stride"] < 0.3  # the chain kept the first layer's gain ...
    assert whole["fitness"] > blind["fitness"] + 0.1  # ... which its own term would have spoiled


def test_handover_keeps_the_previous_layers_result_when_it_does_better(tmp_path):
    from pgrc.config import SelectionConfig
    from pgrc.learning import race

    res = run(config(seed=1, budget=BudgetConfig(factor=4), selection=SelectionConfig(handover=True, lookahead=False)),
              tmp_path)
    evals = read_jsonl(tmp_path / "evaluations.jsonl")
    for name, s in res["strategies"].items():
        last = s["layers"][str(len(s["behaviors"]))]
        h, session = last["handover"], last["session"]
        mine = [e for e in evals if e["session"] == session and e["role"] == "handover"]
        own, chain = ([x["fitness"] for e in mine[i::2] for x in e["experiments"]] for i in (0, 1))
        verdict = race.decide([np.array(own), np.array(chain)], 0.95)  # the decision, from the journal alone
        assert h["kept"] == ("chain start" if verdict.chosen == 1 else "start") == "start"
        assert h["start"] == pytest.approx(np.mean(own)) and h["start"] > h["chain start"]
        first = next(e for e in evals if e["session"] == session and e["role"] == "center")
        previous = _returned(s["layers"][str(len(s["behaviors"]) - 1)])
        assert all(math.isclose(first["params"][n], v) for n, v in previous.items())  # it went on from layer 2's


def test_handover_is_off_by_default_and_recorded_when_on(tmp_path):
    from pgrc.config import SelectionConfig

    off = run(config(budget=BudgetConfig(factor=2)), tmp_path / "off")
    assert all("handover" not in layer for s in off["strategies"].values() for layer in s["layers"].values())
    on = run(config(budget=BudgetConfig(factor=2), selection=SelectionConfig(handover=True)), tmp_path / "on")
    for s in on["strategies"].values():
        last = s["layers"][str(len(s["behaviors"]))]
        assert last["handover"]["kept"] in ("start", "chain start") and last["evaluations"] <= last["budget"]
    evals = read_jsonl(tmp_path / "on" / "evaluations.jsonl")
    handover = [e for e in evals if e["role"] == "handover"]
    assert handover and all(e["layer"] == 3 for e in handover)
    seeds = [[x["seed"] for x in e["experiments"]] for e in handover[:2]]
    assert seeds[0] == seeds[1]  # the two starts on the same seeds
