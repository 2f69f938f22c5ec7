"""algorithm=nevergrad and algorithm=optuna: each library's own ask/tell inside pgrc, as deterministic
and resumable as pgrc's own optimizers, its bad options refused in one line; and
``selection.rule=recommendation``, what a session returns when the library's own pick is wanted.

Synthetic world, tiny budgets (``budget.factor=2``), the real libraries (the ``test`` extra
installs nevergrad and cmaes; optuna comes with it).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import PAPER, UNUSED, command

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, EvaluatorConfig, FinalConfig, RunConfig, SelectionConfig
from pgrc.errors import ConfigError
from pgrc.optimizers.nevergrad import Nevergrad
from pgrc.optimizers.optuna import Optuna
from pgrc.runs.records import scrub

#: one of each library's optimizers or samplers per case (their ids name them)
CASES = {
    "ngopt": AlgorithmConfig("nevergrad", optimizer="NGOpt"),
    "tbpsa": AlgorithmConfig("nevergrad", optimizer="TBPSA", batch=2),
    "tpe": AlgorithmConfig("optuna", sampler="tpe", n_startup_trials=3),
    "optuna-cmaes": AlgorithmConfig("optuna", sampler="cmaes", batch=2),
}


def small(alg: dict, **kw) -> RunConfig:
    base = dict(algorithm=alg, strategies={"S1": PAPER["S1"]}, extra_parameters=UNUSED, progress=False, seed=5,
                repeats=2, budget=BudgetConfig(factor=2), final=FinalConfig(repeats=2), sinks=["journal"])
    base.update(kw)
    return RunConfig(**base)


def journal(d: Path) -> dict[str, list]:
    return {n: scrub([json.loads(l) for l in (d / n).read_text().splitlines()])
            for n in ("evaluations.jsonl", "iterations.jsonl")}


def results(d: Path) -> dict:
    return scrub(json.loads((d / "results.json").read_text()))


@pytest.fixture(scope="module", params=["ngopt", "optuna-cmaes"])
def reference(request, tmp_path_factory):
    d = tmp_path_factory.mktemp(request.param) / "run"
    res = run(small(CASES[request.param]), d)
    assert res["status"] == "ok", res.get("error")
    return request.param, d


def test_the_seed_reaches_the_library_and_only_the_seed():
    """Same generator → the same points, whatever else; another seed → other points."""
    x0, eps, learn = np.full(6, 0.5), np.full(6, 0.1), np.ones(6, bool)
    for cls, opts in ((Nevergrad, {"optimizer": "TBPSA", "batch": 4}), (Optuna, {"sampler": "tpe", "batch": 4})):
        def points(seed):
            opt = cls(x0, eps, learn, np.random.default_rng(seed), **opts)
            opt.budget = 40
            out = []
            for _ in range(4):
                pts = opt.ask()
                opt.tell(pts, [-float(np.sum((p - 0.3) ** 2)) for p in pts])
                out += [p.tolist() for p in pts]
            return out

        assert points(1) == points(1) and points(1) != points(2), cls.name


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_two_workers_give_the_journal_of_one(name, tmp_path):
    """Same seed → the same journal and results with one worker and with two (each library, batch 1 and 2)."""
    one, two = tmp_path / "one", tmp_path / "two"
    run(small(CASES[name]), one)
    run(small(CASES[name], evaluator=EvaluatorConfig("process", workers=2)), two)
    assert journal(two) == journal(one)
    a, b = results(two), results(one)
    assert a["config"].pop("evaluator") != b["config"].pop("evaluator")
    assert a == b


@pytest.mark.parametrize("share", [0.1, 0.45, 0.8])
def test_a_run_cut_as_kill_9_leaves_it_resumes_to_the_same_run(reference, tmp_path, share):
    """The journal's prefix (a torn last line) and no results.json, as a kill -9 leaves a run;
    ``resume`` replays the journal through the library's ask/tell and ends as the uninterrupted run."""
    name, ref = reference
    d = tmp_path / "cut"
    shutil.copytree(ref, d)
    (d / "results.json").unlink()
    ev = (d / "evaluations.jsonl").read_bytes().splitlines(keepends=True)
    it = (d / "iterations.jsonl").read_bytes().splitlines(keepends=True)
    k = int(share * len(ev))
    (d / "evaluations.jsonl").write_bytes(b"".join(ev[:k]) + ev[k][:25])
    (d / "iterations.jsonl").write_bytes(b"".join(it[: max(0, int(share * len(it)) - 1)]))
    run(small(CASES[name]), d, resume=True)
    assert journal(d) == journal(ref) and results(d) == results(ref)


def test_recommendation_rule_returns_the_librarys_pick_and_races_nothing(tmp_path):
    rec = run(small(CASES["ngopt"], selection=SelectionConfig(rule="recommendation")), tmp_path / "rec")
    race = run(small(CASES["ngopt"]), tmp_path / "race")
    assert rec["status"] == race["status"] == "ok"
    roles = {n: [json.loads(l)["role"] for l in (tmp_path / n / "evaluations.jsonl").read_text().splitlines()]
             for n in ("rec", "race")}
    assert "race" not in roles["rec"] and "race" in roles["race"]
    assert roles["rec"].count("policy") > roles["race"].count("policy")  # the race's share goes to learning


def test_the_session_gives_nevergrad_its_budget_and_the_library_recommends():
    rng = np.random.default_rng(0)
    x0, learn = np.full(4, 0.5), np.array([True, True, False, True])
    opt = Nevergrad(x0, np.full(4, 0.1), learn, rng, optimizer="NGOpt", batch=3)
    opt.budget = 30
    target = np.array([0.2, 0.8, 0.5, 0.7])
    for _ in range(10):
        pts = opt.ask()
        assert len(pts) == 3 and all(p[2] == 0.5 for p in pts)  # the unlearned parameter stays at the start
        opt.tell(pts, [-float(np.sum((p - target) ** 2)) for p in pts])
    assert opt._ng.budget == 30 and np.sum((opt.recommendation() - target) ** 2) < np.sum((x0 - target) ** 2)
    o = Optuna(x0, np.full(4, 0.1), learn, np.random.default_rng(0), sampler="cmaes")
    best = -np.inf
    for _ in range(8):
        pts = o.ask()
        f = [-float(np.sum((p - target) ** 2)) for p in pts]
        best = max(best, *f)
        o.tell(pts, f)
    rec = o.recommendation()  # Optuna's best trial
    assert rec[2] == 0.5 and -float(np.sum((rec - target) ** 2)) == best


@pytest.mark.parametrize("options,words", [
    ({"optimizer": "NGopt"}, ["algorithm.optimizer='NGopt'", "did you mean NGOpt", "TBPSA", "registry"]),
    ({"optimizer": ""}, ["algorithm.optimizer=''", "registry"]),
    ({"batch": 0}, ["algorithm.batch=0", "[1, 10000]"]),
    ({"sigma": 1.5}, ["algorithm.sigma=1.5", "[0.001, 1]"]),
    ({"sigma": 1e-300}, ["algorithm.sigma=1e-300", "[0.001, 1]"]),  # a step of 0.1 % of a range at least
    ({"noisy": "yes"}, ["algorithm.noisy='yes'", "true or false"]),
])
def test_bad_nevergrad_options_are_one_line(options, words):
    with pytest.raises(ConfigError) as e:
        Nevergrad.Options(**options)
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


@pytest.mark.parametrize("options,words", [
    ({"sampler": "cma"}, ["algorithm.sampler='cma'", "tpe, cmaes, random"]),
    ({"batch": -1}, ["algorithm.batch=-1"]),
    ({"sigma0": 0.0}, ["algorithm.sigma0=0.0", "[0.001, 1]"]),
    ({"sigma0": 1e-300}, ["algorithm.sigma0=1e-300", "[0.001, 1]"]),
    ({"n_startup_trials": 2.5}, ["algorithm.n_startup_trials=2.5", "integer"]),
])
def test_bad_optuna_options_are_one_line(options, words):
    with pytest.raises(ConfigError) as e:
        Optuna.Options(**options)
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


@pytest.mark.slow
@pytest.mark.parametrize("args,missing,words", [
    (["algorithm=nevergrad"], "nevergrad", ['pip install -e ".[nevergrad]"', "algorithm=nevergrad"]),
    (["algorithm=optuna"], "optuna", ['pip install -e ".[optuna]"', "algorithm=optuna"]),
    (["algorithm=optuna", "algorithm.sampler=cmaes"], "cmaes", ['pip install -e ".[optuna]"', "'cmaes'"]),
    (["algorithm=nevergrad", "algorithm.optimizer=NoSuchOpt"], None, ["algorithm.optimizer='NoSuchOpt'", "NGOpt"]),
    (["algorithm=optuna", "algorithm.sampler=grid"], None, ["algorithm.sampler='grid'", "tpe, cmaes, random"]),
])
def test_the_command_refuses_in_one_line_before_writing(tmp_path, args, missing, words):
    """``pgrc`` as a user types it; a library that is not installed is a module on the path that
    fails to import, as a missing package does."""
    env = dict(os.environ)
    if missing:
        stub = tmp_path / "stub"
        stub.mkdir()
        (stub / f"{missing}.py").write_text(f"raise ModuleNotFoundError('No module named {missing}', name={missing!r})\n")
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(stub), env.get("PYTHONPATH")]))
    run_dir = tmp_path / "run"
    proc = subprocess.run(command("pgrc") + args + ["scenario=synthetic", "rerun=off", "budget.factor=2",
                                                    f"hydra.run.dir={run_dir}"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("pgrc: error: ") and all(w in lines[0] for w in words), lines[0]
    assert not run_dir.exists()


@pytest.mark.slow
def test_the_options_are_listed_by_pgrc_plugins():
    proc = subprocess.run(command("pgrc-plugins") + ["--options"], capture_output=True,
                          text=True, timeout=300, env={**os.environ, "COLUMNS": "200"})
    assert proc.returncode == 0, proc.stderr
    for key in ("algorithm.optimizer", "algorithm.noisy", "algorithm.sampler", "algorithm.n_startup_trials"):
        assert key in proc.stdout


@pytest.mark.parametrize("args", [["algorithm=nevergrad", "algorithm.optimizer=TBPSA"], ["algorithm=optuna"]])
def test_the_learn_preset_composes_with_each_library(args):
    """experiment=learn sets algorithm.eps (the parameter space's ε): each library's options take it too."""
    from hydra import compose as hydra_compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    import pgrc.commands.run
    from pgrc.config import validate

    pgrc.commands.run.register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
            cfg = OmegaConf.to_object(hydra_compose("config", overrides=["experiment=learn", *args, "algorithm.batch=2"]))
    finally:
        GlobalHydra.instance().clear()
    validate(cfg)
    assert (cfg.algorithm.eps, cfg.algorithm.batch, cfg.common_random_numbers, cfg.budget.factor) == (0.1, 2, True, 10)
