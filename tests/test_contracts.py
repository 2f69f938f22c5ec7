"""The contracts a plugin author relies on: the optimizer protocol, plugin options, faults as
failed experiments with their reason, and a run in which everything failed not ending "ok"."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from pgrc.api import run
from pgrc.optimizers.cmaes import CMAES
from pgrc.optimizers.random_search import RandomSearch
from pgrc.config import AlgorithmConfig, BudgetConfig, FaultConfig, FinalConfig, RunConfig, ScenarioConfig
from pgrc.errors import ConfigError, PluginError, TooManyFailures
from pgrc.hookspecs import hookimpl
from pgrc.runs.journal import read_jsonl
from pgrc.runs.records import scrub
from pgrc.optimizers import PG, Optimizer, Step
from pgrc.optimizers.pg_rc import PGRC
from pgrc.world import FitnessTerm

from conftest import PAPER


def config(**kw):
    base = dict(strategies={"S1": PAPER["S1"]}, scenario=ScenarioConfig("synthetic"), progress=False,
                budget=BudgetConfig(3), final=FinalConfig(repeats=2), repeats=1, sinks=["journal"])
    base.update(kw)
    return RunConfig(**base)


@pytest.mark.parametrize("cls, opts", [(PG, {}), (PGRC, {}), (CMAES, {"sigma0": 0.2}), (RandomSearch, {"batch": 4})])
def test_every_optimizer_keeps_unlearned_parameters_and_restores_exactly(cls, opts):
    learn = np.array([True, False, True, True])
    x0 = np.full(4, 0.4)
    opt = cls(x0, np.full(4, 0.1), learn, np.random.default_rng(3), **opts)
    f = lambda x: -float(np.sum((x - 0.7) ** 2))
    for _ in range(2):
        pts = opt.ask()
        assert len(pts) == opt.batch_size()
        assert all(np.all(p[~learn] == x0[~learn]) and np.all((0 <= p) & (p <= 1)) for p in pts)
        assert isinstance(opt.tell(pts, [f(p) for p in pts]), Step)
    saved = pickle.loads(pickle.dumps(opt.state()))
    first = [p.copy() for p in opt.ask()]
    opt.tell(first, [f(p) for p in first])
    opt.restore(saved)
    again = opt.ask()
    assert all(np.array_equal(a, b) for a, b in zip(first, again))


@pytest.mark.parametrize("name, opts", [("cmaes", {"sigma0": 0.1}), ("random", {}), ("pg", {}), ("pgrc_paper", None)])
def test_every_builtin_optimizer_learns_through_the_same_loop(tmp_path, name, opts):
    alg = AlgorithmConfig("pgrc", relevance_rule="paper", relevance_warmup=0) if opts is None else AlgorithmConfig(name, **opts)
    res = run(config(algorithm=alg, budget=BudgetConfig(6)), tmp_path)
    s1 = res["strategies"]["S1"]
    assert s1["fitness"] > s1["start_fitness"]  # learning pays on the synthetic world, for every optimizer
    assert "optimism" in s1 and isinstance(s1["worse_than_start"], bool)
    assert res["evaluations"] == len(read_jsonl(tmp_path / "evaluations.jsonl"))


def test_unknown_and_bad_options_are_one_line_from_python_too(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown key 'algorithm.sigma0'; valid keys of algorithm: eta"):
        run(config(algorithm=AlgorithmConfig("pg", sigma0=0.1)), tmp_path / "a")
    with pytest.raises(ConfigError, match=r"algorithm.sigma0=2 is invalid"):
        run(config(algorithm=AlgorithmConfig("cmaes", sigma0=2)), tmp_path / "b")
    with pytest.raises(ConfigError, match=r"unknown key 'scenario.options.nois'"):
        run(config(scenario=ScenarioConfig("synthetic", {"nois": 0.1})), tmp_path / "c")
    assert not any((tmp_path / d).exists() for d in "abc")


class Incomplete(Optimizer):
    name = "incomplete"

    def batch_size(self):
        return 1


@hookimpl
def pgrc_register_optimizers(register):
    register("incomplete", Incomplete)


def test_an_optimizer_missing_a_member_is_named_before_any_experiment(tmp_path):
    import sys

    with pytest.raises(PluginError, match=r"algorithm 'incomplete' \(Incomplete\) does not implement ask, center, tell"):
        run(config(algorithm=AlgorithmConfig("incomplete")), tmp_path, extra_plugins=[sys.modules[__name__]])


# -- tell: the points back, and every fitness the optimizer asked for, its center's included ------


@pytest.mark.parametrize("cls", [PG, PGRC])
def test_a_told_center_is_kept_and_a_foreign_point_is_adopted_only_if_it_beats_it(cls):
    opt = cls(np.full(3, 0.5), np.full(3, 0.1), np.ones(3, bool), np.random.default_rng(0))
    assert opt.tell([np.full(3, 0.9)], [1.0], kind="foreign").adopted is None  # a center never told: none beats it
    pts = opt.ask()
    opt.tell(pts, [float(p.sum()) for p in pts])
    center = opt.center.copy()
    assert isinstance(opt.tell([center], [0.6], kind="center"), Step) and opt.center_fitness == 0.6  # kept
    worse = opt.tell([np.full(3, 0.1), np.full(3, 0.2)], [0.4, 0.6], kind="foreign")  # 0.6 only ties
    assert worse.adopted is None and np.array_equal(opt.center, center) and opt.center_fitness == 0.6
    better = opt.tell([np.full(3, 0.1), np.full(3, 0.9), np.full(3, 0.8)], [0.5, 0.7, 0.7], kind="foreign")
    assert better.adopted == 1  # the best, the first of equals
    assert np.array_equal(opt.center, np.full(3, 0.9)) and opt.center_fitness == 0.7
    assert np.array_equal(opt.recommendation(), np.full(3, 0.9))  # a jump starts a new trail of centers
    pts = opt.ask()
    assert len(pts) == 2 and all(np.all(np.abs(p - 0.9) <= 0.1 + 1e-12) for p in pts)  # it asks from there
    with pytest.raises(ValueError, match=r"the 2 points ask\(\) returned"):  # a batch: the points it asked
        opt.tell([pts[0], np.full(3, 0.1)], [0.0, 0.0])
    with pytest.raises(ValueError, match="center"):
        opt.tell([np.full(3, 0.1)], [0.5], kind="center")  # not its center
    with pytest.raises(ValueError, match="kind is one of batch, center, foreign"):
        opt.tell([center], [0.5], kind="centre")


def test_cmaes_takes_the_told_points_instead_of_the_ones_it_asked():
    learn = np.array([True, True, False, True])

    def fresh():
        return CMAES(np.full(4, 0.3), np.full(4, 0.1), learn, np.random.default_rng(5), sigma0=0.1)

    asked, other = fresh(), fresh()
    pa, po = asked.ask(), other.ask()
    assert all(np.array_equal(a, b) for a, b in zip(pa, po))
    f = [float(v) for v in np.linspace(0.0, 1.0, len(pa))]
    asked.tell(pa, f)
    elsewhere = [np.full(4, 0.7) for _ in po]  # points it did not sample, told as its batch
    other.tell(elsewhere, f)
    assert np.all(np.abs(asked.center[learn] - 0.3) < 0.15)  # the asked samples keep it near its start
    assert np.all(other.center[learn] > asked.center[learn] + 0.1)  # the told ones pulled its mean to them
    assert asked.center[2] == other.center[2] == 0.3  # an unlearned parameter stays at the start
    assert asked.tell([asked.center], [0.25], kind="center") == Step() and asked.mean_fitness == 0.25
    with pytest.raises(ValueError, match="takes no foreign points"):
        asked.tell([np.full(4, 0.5)], [1.0], kind="foreign")


def test_random_search_takes_the_told_points():
    opt = RandomSearch(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(1), batch=3)
    opt.ask()
    opt.tell([np.full(2, 0.1), np.full(2, 0.2), np.full(2, 0.3)], [0.1, 0.9, 0.2])
    assert np.array_equal(opt.center, np.full(2, 0.2))
    with pytest.raises(ValueError, match="is told its batch only"):
        opt.tell([opt.center], [0.5], kind="center")


class Spy(PGRC):
    """PG-RC noting every ``tell`` it gets: (kind, fitness)."""

    name = "spy"
    calls: list = []

    def tell(self, points, fitness, kind="batch"):
        Spy.calls.append((kind, [float(v) for v in fitness]))
        return super().tell(points, fitness, kind)


class SpyPlugin:
    @staticmethod
    @hookimpl
    def pgrc_register_optimizers(register):
        register("spy", Spy)


def test_the_learner_tells_every_fitness_the_optimizer_asked_for_and_its_contiguity_trials(tmp_path):
    """Policies as its batches, its centers (after the start) as kind="center", contiguity's trials as
    kind="foreign": in the journal's order, nothing left out, nothing else told; the run is PG-RC's."""
    Spy.calls = []
    cfg = config(strategies=PAPER, algorithm=AlgorithmConfig("spy"), budget=BudgetConfig(4), seed=3)
    spied = run(cfg, tmp_path / "spy", extra_plugins=[SpyPlugin])
    kind_of = {"policy": "batch", "center": "center", "contiguity": "foreign"}
    journal = [(kind_of[e["role"]], e["fitness"]) for e in read_jsonl(tmp_path / "spy" / "evaluations.jsonl")
               if e["role"] in kind_of and not (e["role"] == "center" and e["iteration"] == 0)]
    told = [(kind, f) for kind, fs in Spy.calls for f in fs]
    assert told == journal and {k for k, _ in Spy.calls} == {"batch", "center", "foreign"}
    adopted = [r for r in read_jsonl(tmp_path / "spy" / "iterations.jsonl") if r["adopted"]]
    assert adopted  # contiguity moved a session, by the optimizer's own rule (Step.adopted)
    plain = run(dataclasses.replace(cfg, algorithm=AlgorithmConfig("pgrc")), tmp_path / "pgrc")
    assert scrub(plain["strategies"]) == scrub(spied["strategies"])


def documented_optimizer(monkeypatch):
    """docs/writing-optimizers.md's example package as a reader writes it: its my_es/__init__.py block."""
    import sys
    import types
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "writing-optimizers.md").read_text()
    block = text.split("`my_es/__init__.py`:", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    module = types.ModuleType("my_es")
    monkeypatch.setitem(sys.modules, "my_es", module)  # importable while the test runs, as if installed
    exec(compile(block, "docs/writing-optimizers.md: my_es/__init__.py", "exec"), module.__dict__)
    return module


def test_the_documented_example_optimizer_runs_as_written(tmp_path, monkeypatch):
    my_es = documented_optimizer(monkeypatch)
    res = run(config(algorithm=AlgorithmConfig("one_plus_lambda", lam=6), budget=BudgetConfig(6)), tmp_path,
              extra_plugins=[my_es])
    assert res["status"] == "ok" and res["algorithm"] == "one_plus_lambda"
    iterations = read_jsonl(tmp_path / "iterations.jsonl")
    assert iterations and all("parent_fitness" in r["info"] for r in iterations)
    centers = [e for e in read_jsonl(tmp_path / "evaluations.jsonl") if e["role"] == "center" and e["iteration"] > 0]
    assert len(centers) == len(iterations)  # evaluates_center: the parent re-evaluated (and told) each generation


class NoStep(RandomSearch):
    name = "no_step"

    def tell(self, points, fitness, kind="batch"):
        super().tell(points, fitness, kind)


class NoKind(RandomSearch):
    name = "no_kind"
    evaluates_center = True  # ... but its tell takes no kind

    def tell(self, points, fitness):
        return super().tell(points, fitness)


class BadTells:
    @staticmethod
    @hookimpl
    def pgrc_register_optimizers(register):
        register("no_step", NoStep)
        register("no_kind", NoKind)


@pytest.mark.parametrize("name, message", [
    ("no_step", r"algorithm 'no_step': tell\(\) of session L1\.\d returned NoneType, not a pgrc.optimizers.Step"),
    ("no_kind", r"algorithm 'no_kind': tell\(kind='center'\) of session L1\.\d failed: TypeError: .*'kind'"),
])
def test_a_tell_that_breaks_the_protocol_stops_the_run_in_one_line(tmp_path, name, message):
    with pytest.raises(PluginError, match=message) as info:
        run(config(algorithm=AlgorithmConfig(name)), tmp_path, extra_plugins=[BadTells])
    assert "\n" not in str(info.value)
    import json

    assert json.loads((tmp_path / "results.json").read_text())["status"] == "failed"


def term_returning(value):
    class Bad(FitnessTerm):
        name, world, role = "bad", "synthetic", "approach"

        def score(self, trace):
            return value

    class Plugin:
        @staticmethod
        @hookimpl
        def pgrc_register_fitness_terms(register):
            register(Bad)

    return Plugin


@pytest.mark.parametrize("value", [5.0, -3.0, "0.5", float("nan")])
def test_a_term_outside_0_1_fails_its_experiments_with_the_reason(tmp_path, value):
    cfg = config(strategies={"A": ["fast_approach"]}, extra_parameters={}, fitness={"weights": {"bad": 1.0}},
                 faults=FaultConfig(min_experiments=1000))
    from pgrc.config import FitnessConfig

    cfg.fitness = FitnessConfig(weights={"bad": 1.0}, layers={"1": ["bad"]})
    with pytest.raises(TooManyFailures, match="all .* experiments failed"):
        run(cfg, tmp_path, extra_plugins=[term_returning(value)])
    first = read_jsonl(tmp_path / "evaluations.jsonl")[0]
    assert first["status"] == "failed" and "fitness term 'bad' returned" in first["error"]
    assert "[0, 1]" in first["error"]
    import json

    assert json.loads((tmp_path / "results.json").read_text())["status"] == "stopped"
