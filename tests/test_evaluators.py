"""Evaluators: serial, the process pool and Ray give the same results; workers that die and
experiments that hang are retried, then recorded; nested launchers work.

Faults are real: plugins in tests/plugins/ kill their worker process (``os._exit``) or loop
forever, and a worker is killed with SIGKILL mid-batch on the soccer world. Ray is a real local
instance with 2 CPUs, started once for this module.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, EvaluatorConfig, FinalConfig, RunConfig
from pgrc.errors import ConfigError
from pgrc.evaluation.evaluators import LIMIT_FLOOR_S, WALL_PER_SIM_S, ProcessEvaluator, SerialEvaluator
from pgrc.evaluation.experiment import ExperimentRunner, Job, RunnerSpec, import_plugins
from pgrc.runs.journal import read_jsonl
from pgrc.params import ParameterSpace
from pgrc.plugins import load_registry

from conftest import PAPER, UNUSED, command

pytestmark = pytest.mark.slow  # process pools, Ray, launchers, killed workers

PLUGINS = str(Path(__file__).parent / "plugins")
WEIGHTS = {"approach": 1.0, "control": 1.0, "kick": 1.0}


@pytest.fixture(scope="module")
def markers(tmp_path_factory):
    """Where dies_once_kick marks the experiments that already killed their worker. Set in the
    environment before Ray starts: Ray's workers inherit the environment of ray.init."""
    path = tmp_path_factory.mktemp("markers")
    old = os.environ.get("PGRC_TEST_MARKERS")
    os.environ["PGRC_TEST_MARKERS"] = str(path)
    yield path
    if old is None:
        os.environ.pop("PGRC_TEST_MARKERS")
    else:
        os.environ["PGRC_TEST_MARKERS"] = old


@pytest.fixture(scope="module")
def ray_local(markers):
    """One local Ray instance (2 CPUs) of the module's own, never a cluster already running on the
    machine (`ray start`, RAY_ADDRESS); RayEvaluator reuses it."""
    import logging

    import ray  # the [test] extra installs it: a missing Ray fails here instead of skipping

    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level=logging.WARNING)
    yield ray
    ray.shutdown()


@pytest.fixture
def plugins_path(monkeypatch, markers):
    """tests/plugins importable here and, through the evaluators, in their workers; no marker yet."""
    monkeypatch.syspath_prepend(PLUGINS)
    for f in markers.iterdir():
        f.unlink()
    return markers


def synthetic_jobs(kick: str, n: int, registry) -> list[Job]:
    space = ParameterSpace.from_groups([registry.group(g, "synthetic") for g in ("gait", "control", "kick")], 0.1)
    params = space.as_dict(space.init_unit())
    return [Job(("fast_approach", "gradual_reach", kick), params, WEIGHTS, seed) for seed in range(n)]


def evaluator(name: str, spec: RunnerSpec, registry=None, **options):
    if name == "serial":
        return SerialEvaluator(spec, registry, **options)
    if name == "process":
        return ProcessEvaluator(spec, **{"workers": 2, **options})
    from pgrc.evaluation.ray_evaluator import RayEvaluator

    return RayEvaluator(spec, **{"workers": 2, **options})


def same(a, b) -> bool:
    """Outcomes equal in everything but wall time and retry count."""
    return [(o.seed, o.fitness, o.terms, o.sim_time, o.status, o.error) for o in a] == \
           [(o.seed, o.fitness, o.terms, o.sim_time, o.status, o.error) for o in b]


def config(**kw) -> RunConfig:
    base = dict(algorithm=AlgorithmConfig(name="pgrc"), strategies=PAPER, extra_parameters=UNUSED, progress=False,
                budget=BudgetConfig(factor=2), final=FinalConfig(repeats=2))
    base.update(kw)
    return RunConfig(**base)


def journal(run_dir: Path) -> list[dict]:
    out = []
    for e in read_jsonl(run_dir / "evaluations.jsonl"):
        for x in e["experiments"]:
            x.pop("wall_time")
            x.pop("retries")
        out.append(e)
    return out


def retries(run_dir: Path) -> int:
    return sum(x["retries"] for e in read_jsonl(run_dir / "evaluations.jsonl") for x in e["experiments"])


# -- identity ------------------------------------------------------------------------------------


def test_serial_process_and_ray_give_identical_journals(tmp_path, ray_local):
    run(config(evaluator=EvaluatorConfig(name="serial")), tmp_path / "serial")
    run(config(evaluator=EvaluatorConfig(name="process", workers=2)), tmp_path / "process")
    run(config(evaluator=EvaluatorConfig(name="ray", workers=2)), tmp_path / "ray")
    ref = journal(tmp_path / "serial")
    assert ref and journal(tmp_path / "process") == ref and journal(tmp_path / "ray") == ref
    for name in ("process", "ray"):
        assert (tmp_path / name / "iterations.jsonl").read_text() == (tmp_path / "serial" / "iterations.jsonl").read_text()
        assert retries(tmp_path / name) == 0


# -- dead workers ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["process", "ray"])
def test_a_dead_worker_loses_only_its_experiment_which_is_retried(tmp_path, plugins_path, name, request):
    if name == "ray":
        request.getfixturevalue("ray_local")
    cfg = dict(strategies={"X": ["fast_approach", "gradual_reach", "dies_once_kick"]}, extra_parameters={},
               algorithm=AlgorithmConfig(name="pg"), plugins=["faulty_worker"])
    run(config(evaluator=EvaluatorConfig(name="serial"), **cfg), tmp_path / "serial")
    res = run(config(evaluator=EvaluatorConfig(name=name, workers=2), **cfg), tmp_path / name)
    deaths = len(list(plugins_path.iterdir()))
    assert deaths > 0 and retries(tmp_path / name) == deaths  # each death re-ran exactly the one experiment
    assert journal(tmp_path / name) == journal(tmp_path / "serial")  # as if nothing had happened
    assert res["status"] == "ok" and all(x["status"] == "ok" for e in journal(tmp_path / name) for x in e["experiments"])


@pytest.mark.parametrize("name", ["process", "ray"])
def test_an_experiment_that_always_kills_its_worker_is_recorded_after_its_retries(plugins_path, name, request):
    if name == "ray":
        request.getfixturevalue("ray_local")
    reg = load_registry(import_plugins(["dying_worker"]))
    jobs = synthetic_jobs("suicidal_kick", 6, reg)
    jobs[2] = Job(jobs[2].chain, {**jobs[2].params, "kick.k1_tilt1": 0.2}, WEIGHTS, jobs[2].seed)  # it always dies
    ev = evaluator(name, RunnerSpec("synthetic", {}, ("dying_worker",)), retries=1)
    try:
        outs = ev.run(jobs)
        again = ev.run(jobs[:2])  # the pool is whole again
    finally:
        ev.close()
    assert [o.status for o in outs] == ["ok", "ok", "failed", "ok", "ok", "ok"]
    assert "worker died" in outs[2].error and "2 attempt(s)" in outs[2].error and outs[2].retries == 1
    assert "\n" not in outs[2].error
    assert [o.retries for i, o in enumerate(outs) if i != 2] == [0] * 5  # the others lost nothing
    assert same(again, outs[:2])


def soccer_jobs(n: int) -> list[Job]:
    return [Job(("fast_approach",), {}, {"approach": 1.0}, seed) for seed in range(n)]


@pytest.mark.parametrize("name", ["process", "ray"])
def test_kill_9_of_a_worker_mid_batch_on_the_soccer_world_changes_nothing(name, request):
    if name == "ray":
        request.getfixturevalue("ray_local")
    jobs = soccer_jobs(24)
    spec = RunnerSpec("attack_left", {})
    serial = SerialEvaluator(spec).run(jobs)
    ev = evaluator(name, spec)
    killed: list[int] = []

    def killer():  # mid-batch: the other worker is up, and the killed one has experiments left to run
        while ev.batch is None or len(ev.batch.queue) > len(jobs) - 4 or len(ev.pids) < 2:
            time.sleep(0.005)
        pid = ev.pids[0][0] if name == "ray" else ev.pids[0]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    try:
        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        outs = ev.run(jobs)
        thread.join(5)
    finally:
        ev.close()
    assert killed and same(outs, serial) and all(o.status == "ok" for o in outs)
    assert sum(o.retries for o in outs) == 1  # exactly the experiment the killed worker was running


# -- time limits ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["serial", "process", "ray"])
def test_a_hung_experiment_is_stopped_at_its_limit_retried_once_and_recorded(plugins_path, name, request):
    if name == "ray":
        request.getfixturevalue("ray_local")
    reg = load_registry(import_plugins(["faulty_worker"]))
    jobs = synthetic_jobs("hanging_kick", 8, reg)
    ev = evaluator(name, RunnerSpec("synthetic", {}, ("faulty_worker",)), reg if name == "serial" else None,
                   timeout_s=1.0)
    t0 = time.perf_counter()
    try:
        outs = ev.run(jobs)
    finally:
        ev.close()
    hung = [o for o in outs if o.status == "failed"]
    assert hung and len(hung) < len(outs)  # the hanging ones (the same in every evaluator) and only those
    assert all(o.error.startswith("timed out") and "evaluator.timeout_s=1" in o.error and o.retries == 1 for o in hung)
    assert all(o.status == "ok" and o.retries == 0 for o in outs if o not in hung)
    # killed at the limit, not waited for (a hung experiment never returns); the slack covers a loaded
    # machine's start-up of workers (Ray's took 38 s with a learning study on both cores)
    assert time.perf_counter() - t0 < 2.0 * len(hung) + 120
    assert [o.seed for o in hung] == [0, 1]  # picked by the experiments' own generators


def test_the_default_limit_derives_from_the_scenario_bound(registry):
    soccer = ExperimentRunner(RunnerSpec("attack_left", {"settle": 0.5}), registry)
    chain = ("fast_approach", "rotational_carry", "head_straight_kick")
    bound = 0.5 + sum(registry.behavior(b, "soccer").timeout for b in chain)
    assert soccer.time_bound(chain) == pytest.approx(bound)
    ev = SerialEvaluator(RunnerSpec("attack_left", {"settle": 0.5}), registry)
    assert ev.limits(chain) == pytest.approx(LIMIT_FLOOR_S + WALL_PER_SIM_S * bound)
    assert "simulated-time bound" in ev.limits.describe(chain)
    assert SerialEvaluator(RunnerSpec("synthetic", {}), registry, timeout_s=float("inf")).limits(chain) is None


@pytest.mark.parametrize("cls, options, key", [
    (ProcessEvaluator, dict(workers=0), "evaluator.workers=0"),
    (ProcessEvaluator, dict(retries=-1), "evaluator.retries=-1"),
    (ProcessEvaluator, dict(timeout_s=0), "evaluator.timeout_s=0"),
    (ProcessEvaluator, dict(wrokers=2), "unknown key 'evaluator.wrokers'"),
    (SerialEvaluator, dict(workers=2), "use evaluator=process evaluator.workers=2"),
    (SerialEvaluator, dict(timeout_s=-3.0), "evaluator.timeout_s=-3.0"),
])
def test_bad_evaluator_options_fail_in_one_line(cls, options, key):
    with pytest.raises(ConfigError) as info:
        cls(RunnerSpec("synthetic", {}), **options)
    assert key in str(info.value) and "\n" not in str(info.value)


def test_bad_ray_options_fail_in_one_line():
    import ray  # noqa: F401  (the [test] extra installs it)

    from pgrc.evaluation.ray_evaluator import RayEvaluator

    for options, key in [(dict(num_cpus=0), "evaluator.num_cpus=0"),
                         (dict(address="auto", num_cpus=2), "applies only to evaluator.address=local"),
                         (dict(cpus_per_worker=0), "evaluator.cpus_per_worker=0")]:
        with pytest.raises(ConfigError) as info:
            RayEvaluator(RunnerSpec("synthetic", {}), **options)
        assert key in str(info.value) and "\n" not in str(info.value)


# -- Ray specifics -------------------------------------------------------------------------------------


def test_ray_actors_keep_their_world_between_batches(ray_local):
    jobs = soccer_jobs(6)
    ev = evaluator("ray", RunnerSpec("attack_left", {}))
    try:
        first = ev.run(jobs)
        early = set(ev.pids)
        # under load one actor may do the whole first batch while the other is still starting:
        # run batches until both are up (each keeps its world), then check a batch changes no actor
        deadline = time.monotonic() + 120
        while len(ev.pids) < 2 and time.monotonic() < deadline:
            ev.run(jobs[:2])
        pids = sorted(ev.pids)
        second = ev.run(jobs)
        assert early <= set(pids) and sorted(ev.pids) == pids and len(pids) == 2
    finally:
        ev.close()
    assert same(first, second) and all(o.status == "ok" for o in first)
    assert ray_local.is_initialized()  # a Ray instance the evaluator did not start is left running


# -- nested parallelism: Hydra launchers ------------------------------------------------------------


def test_joblib_launcher_with_the_process_evaluator(tmp_path):
    import hydra_plugins.hydra_joblib_launcher  # noqa: F401  (the [test] extra installs it)

    args = ["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "algorithm=pg,pgrc", "seed=0",
            "scenario=synthetic", "evaluator=process", "evaluator.workers=2", "rerun=off", "budget.factor=2",
            "final.repeats=1", "progress=false", f"hydra.sweep.dir={tmp_path / 'mr'}"]
    proc = subprocess.run(command("pgrc") + args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = [json.loads(p.read_text()) for p in sorted((tmp_path / "mr").glob("*/results.json"))]
    assert len(results) == 2 and all(r["status"] == "ok" for r in results)
    evals = [e for d in (tmp_path / "mr").glob("*/") for e in read_jsonl(d / "evaluations.jsonl")]
    assert evals and all(e["status"] == "ok" for e in evals)


# -- sweepers -------------------------------------------------------------------------------------


def test_optuna_sweeps_eta_on_the_synthetic_world(tmp_path):
    import hydra_plugins.hydra_optuna_sweeper  # noqa: F401  (the [test] extra installs it)
    args = ["-m", "hydra/sweeper=optuna", "algorithm.eta=interval(1,5)", "hydra.sweeper.n_trials=3",
            "hydra.sweeper.sampler.seed=0", "scenario=synthetic",
            "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=1", "progress=false",
            f"hydra.sweep.dir={tmp_path / 'mr'}"]
    proc = subprocess.run(command("pgrc") + args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    import yaml

    best = yaml.safe_load((tmp_path / "mr" / "optimization_results.yaml").read_text())
    assert 1 <= best["best_params"]["algorithm.eta"] <= 5
    finals = [json.loads(p.read_text())["best"]["fitness"] for p in (tmp_path / "mr").glob("*/results.json")]
    assert len(finals) == 3 and best["best_value"] == pytest.approx(max(finals))


# -- the benchmark -----------------------------------------------------------------------------------


def test_bench_evaluators_runs_with_tiny_arguments(tmp_path):
    import sys

    script = Path(__file__).parent.parent / "experiments" / "bench_evaluators.py"
    proc = subprocess.run([sys.executable, str(script), "--tiny", "--no-ray"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [ln for ln in proc.stdout.splitlines() if ln.startswith("| serial") or ln.startswith("| process")]
    assert len(rows) == 2 and all(ln.rstrip().endswith("| True |") for ln in rows)  # outcomes = serial's


@pytest.mark.parametrize("overrides, expected", [
    (["evaluator=serial"], {"name": "serial", "workers": 1, "timeout_s": None}),
    (["evaluator=process", "evaluator.timeout_s=120", "evaluator.retries=1"],
     {"name": "process", "workers": 2, "timeout_s": 120.0, "retries": 1}),
    (["evaluator=ray", "evaluator.address=auto", "evaluator.timeout_s=inf"],
     {"name": "ray", "address": "auto", "workers": None, "timeout_s": float("inf"), "retries": 2}),
])
def test_evaluator_options_compose_from_their_dataclasses(overrides, expected):
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    import pgrc.commands.run
    from pgrc.config import section

    pgrc.commands.run.register_configs()
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
        cfg = OmegaConf.to_object(compose("config", overrides=overrides))
    got = section(cfg.evaluator, "evaluator")
    assert {k: got[k] for k in expected} == expected
