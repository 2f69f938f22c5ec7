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
from pgrc.learning.learner import Learner
from pgrc.plugins import load_registry
from pgrc.learning.session import Request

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
    assert l1 == {"L1.S0": ["S1", "S2", "S3"], "L1.S1": ["S4", "S5"]}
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
    assert budgets == {**{f"L1.S{i}": 110 for i in range(2)}, **{f"L2.S{i}": 40 for i in range(3)},
                       **{f"L3.S{i}": 240 for i in range(5)}}  # 10·k: 11, 4, 23 + the 24th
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
    race = res["strategies"]["S1"]["layers"]["1"]["race"]  # L1.S0 raced its candidates on fresh seeds
    chosen = next(c for c in race if c["chosen"])  # which one wins: tests/test_race.py
    l1_best = {"params": chosen["params"]}
    l2_start = next(e for e in evals if e["session"] == "L2.S0" and e["role"] == "center")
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


def two_sessions(tmp_path, registry):
    cfg = config(strategies={"A": ["fast_approach"], "B": ["aligning_approach"]}, extra_parameters={})
    learner = Learner(cfg, registry, tmp_path)
    a, b = (learner._session(p) for p in learner.layers[0].sessions)
    truth = learner.scenario.ground_truth(learner.strategies, learner.space.names, {"approach": 1.0})
    opt_b = learner.space.to_unit([truth["strategies"]["B"]["optimum"][n] for n in learner.space.names])
    return learner, a, b, opt_b


def place(learner, s, x):
    """Put the session's PG at ``x`` with its center evaluated and told, as after an iteration."""
    s.optimizer.x = np.array(x, float)
    s.center_fitness = learner._evaluate([Request(s, s.optimizer.x, "center", 0)])[0]["fitness"]
    s.optimizer.tell([s.optimizer.x], [s.center_fitness], kind="center")


def test_contiguity_adopts_the_better_point_of_a_near_session(tmp_path, registry):
    learner, a, b, opt_b = two_sessions(tmp_path, registry)
    a.optimizer.x = opt_b.copy()  # A sits at B's optimum (its center never told: it adopts nothing) ...
    off = opt_b.copy()
    off[0] = np.clip(off[0] + 0.2, 0, 1)  # ... and B 0.2 away from it: C = 1/1.2 > T_c = 0.75
    place(learner, b, off)
    before = b.center_fitness
    clusters = learner._contiguity([a, b])
    assert clusters[b.plan.id] == [a.plan.id]
    assert np.allclose(b.optimizer.x, opt_b)  # B continues from A's point, told as a foreign point
    assert learner.adopted == {b.plan.id: a.plan.id}  # the iteration record's `adopted`
    assert b.center_fitness == b.optimizer.center_fitness > before  # the trial's fitness is B's center's now
    assert b.used == 2  # its own center + one contiguity trial, on its own budget


def test_contiguity_ignores_a_far_session(tmp_path, registry):
    learner, a, b, opt_b = two_sessions(tmp_path, registry)
    a.optimizer.x = opt_b.copy()
    far = np.where(opt_b > 0.5, 0.0, 1.0)  # d ≫ 1/3
    b.optimizer.x = far.copy()
    used = b.used
    clusters = learner._contiguity([a, b])
    assert clusters[b.plan.id] == [] and b.used == used
    assert np.array_equal(b.optimizer.x, far)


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
    res = run(cfg, tmp_path, registry=reg)
    l3 = [x for e in read_jsonl(tmp_path / "evaluations.jsonl") if e["layer"] == 3 for x in e["experiments"]]
    failed = [x for x in l3 if x["status"] == "failed"]
    assert failed and all(("non-finite fitness" in x["error"] or "finite number in [0, 1]" in x["error"]) and "broken_kick_term" in x["error"] for x in failed)
    assert all(x["fitness"] == -1.0 for x in failed) and res["status"] == "ok"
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


def _chain_to_its_last_session(tmp_path, registry, handed):
    """S1's sessions down to its last one, whose parent returned ``handed`` (None: ⁰X's own point
    moved to the strategy's optimum); the leaf session is built from it as the learner does."""
    from pgrc.config import SelectionConfig

    cfg = config(strategies={"S1": PAPER["S1"]}, extra_parameters={},
                 selection=SelectionConfig(handover=True, handover_evaluations=4))
    learner = Learner(cfg, registry, tmp_path)
    sessions = [learner._session(lp.sessions[0]) for lp in learner.layers]
    truth = learner.scenario.ground_truth(learner.strategies, learner.space.names,
                                          {"approach": 1.0, "control": 1.0, "kick": 1.0})
    best = learner.space.to_unit([truth["strategies"]["S1"]["optimum"][n] for n in learner.space.names])
    sessions[-2].result_x = best if handed is None else handed
    leaf = learner._session(learner.layers[-1].sessions[0])
    return learner, leaf


def test_handover_starts_the_last_session_from_the_chain_start_when_it_does_better(tmp_path, registry):
    learner, leaf = _chain_to_its_last_session(tmp_path, registry, handed=None)
    bad = np.where(learner.x0 > 0.5, 0.0, 1.0)  # a parent's result far off every optimum
    leaf.x0 = bad
    leaf.optimizer = learner._optimizer(leaf.plan, bad, leaf.mask)
    learner._handover([leaf])
    h = leaf.handover
    assert h["kept"] == "chain start" and h["chain start"] > h["start"] and h["evaluations"] == 4
    assert np.array_equal(leaf.x0, learner.x0) and np.array_equal(leaf.optimizer.center, learner.x0)
    assert leaf.used == 8  # both starts, 4 fresh evaluations each, on the session's budget


def test_handover_keeps_the_previous_layers_result_when_it_does_better(tmp_path, registry):
    learner, leaf = _chain_to_its_last_session(tmp_path, registry, handed=None)
    handed = leaf.x0.copy()
    learner._handover([leaf])
    assert leaf.handover["kept"] == "start" and leaf.handover["start"] > leaf.handover["chain start"]
    assert np.array_equal(leaf.x0, handed) and leaf.used == 8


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
