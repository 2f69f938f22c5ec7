"""The contracts a plugin author relies on: the optimizer protocol, plugin options, faults as
failed experiments with their reason, and a run in which everything failed not ending "ok"."""

from __future__ import annotations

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
        assert isinstance(opt.tell([f(p) for p in pts]), Step)
    saved = pickle.loads(pickle.dumps(opt.state()))
    first = [p.copy() for p in opt.ask()]
    opt.tell([f(p) for p in first])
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
