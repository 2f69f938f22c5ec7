"""What a session returns, and common random numbers: measured on the synthetic world.

    python experiments/bench_selection.py --seeds 20
    python experiments/bench_selection.py --seeds 2 --budget-factor 3     # a smoke run

Rows: PG and pgrc's PG-RC at the paper's protocol (10·k evaluations per session per layer, 2
experiments per evaluation, the 24th kick parameter), each with ``selection.rule=best`` (the
paper's best noisy center), ``race`` with ``selection.confidence=0`` (the best fresh mean) and
pgrc's default race (a challenger must beat the incumbent with evidence), the last also with
common random numbers on.
For every (strategy, seed) pair: its fresh-seed fitness (``final.repeats`` = 10 seeds), its start
re-evaluated on the same seeds, its optimism (learning-time estimate − fresh fitness). Printed per
row: median fresh fitness over the optimum, median optimism, the share of pairs worse than their
start, and the wall time. A second table measures the spread of PG's gradient estimate at the
start point with and without common random numbers (30 estimates: the mean cosine between an
estimate and the true gradient direction, from the world's known optimum).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, FinalConfig, RunConfig, ScenarioConfig, SelectionConfig
from pgrc.plugins import load_registry
from pgrc.presets import strategies

from pgrc.commands.bench import Study

STUDY = Study(
    doc="What a session returns, and common random numbers, on the synthetic world",
    smoke=["--seeds", "1", "--budget-factor", "2", "--estimates", "2"], expect="optimism", seeds="--seeds",
)

PAPER = strategies("paper")
UNUSED = {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]}


def rows():
    """(label, algorithm, rule, race confidence, CRN): the paper's best center, the race's best mean
    (confidence 0), pgrc's default race (a challenger needs evidence), and the default with CRN."""
    for alg in ("pg", "pgrc"):
        yield f"{alg} selection=best", alg, "best", 0.0, False
        yield f"{alg} selection=race confidence=0", alg, "race", 0.0, False
        yield f"{alg} selection=race (default)", alg, "race", 0.95, False
        yield f"{alg} selection=race crn=on", alg, "race", 0.95, True


def study(label, alg, rule, conf, crn, seeds, factor, noise, registry, root):
    fresh, optimism, worse, pairs = [], [], 0, 0
    t = time.perf_counter()
    for seed in seeds:
        cfg = RunConfig(algorithm=AlgorithmConfig(alg), scenario=ScenarioConfig("synthetic", {"noise": noise}),
                        strategies=PAPER, extra_parameters=UNUSED, seed=seed, progress=False,
                        budget=BudgetConfig(factor), final=FinalConfig(repeats=10), selection=SelectionConfig(rule=rule, confidence=conf),
                        common_random_numbers=crn, sinks=["journal"])
        res = run(cfg, Path(root) / f"{label.replace(' ', '_')}_{seed}", registry=registry)
        truth = res["ground_truth"]["strategies"]
        for name, s in res["strategies"].items():
            pairs += 1
            fresh.append(s["fitness"] / truth[name]["fitness"])
            optimism.append(s["optimism"])
            worse += bool(s["worse_than_start"])
    wall = time.perf_counter() - t
    return (f"| {label} | {statistics.median(fresh):.3f} | {statistics.median(optimism):+.4f} | "
            f"{worse}/{pairs} ({worse / pairs:.0%}) | {wall:.1f} s |")


def gradient_spread(crn: bool, noise: float, estimates: int, registry) -> tuple[float, float]:
    """Mean and std of cos(estimate, true gradient) of PG's A at S4's layer-3 start."""
    from pgrc.evaluation.experiment import ExperimentRunner, Job, RunnerSpec
    from pgrc.optimizers import PG
    from pgrc.params import ParameterSpace
    from pgrc.runs.records import experiment_seed

    chain = tuple(PAPER["S4"])
    groups = [registry.group(g, "synthetic") for g in ("gait", "control", "kick")]
    space = ParameterSpace.from_groups(groups)
    runner = ExperimentRunner(RunnerSpec("synthetic", {"noise": noise}), registry)
    weights = {"approach": 1.0, "control": 1.0, "kick": 1.0}
    learn = np.array([n.startswith("kick.") for n in space.names])
    x0 = space.init_unit()

    def f(x, seeds):
        return float(np.mean([runner.run(Job(chain, space.as_dict(x), weights, s)).fitness for s in seeds]))

    h = 1e-3  # the true gradient, by central differences without noise
    quiet = ExperimentRunner(RunnerSpec("synthetic", {"noise": 0.0}), registry)
    true = np.zeros(len(x0))
    for j in np.flatnonzero(learn):
        e = np.zeros(len(x0)); e[j] = h
        up = quiet.run(Job(chain, space.as_dict(x0 + e), weights, 0)).fitness
        dn = quiet.run(Job(chain, space.as_dict(x0 - e), weights, 0)).fitness
        true[j] = (up - dn) / (2 * h)
    cos = []
    for it in range(estimates):
        opt = PG(x0, space.eps, learn, np.random.default_rng(it))
        pts = opt.ask()
        fit = [f(x, [experiment_seed(0, 3, 0, it, "policy", 0 if crn else k, r) for r in range(2)])
               for k, x in enumerate(pts)]
        A = opt.tell(pts, fit).gradient
        n = np.linalg.norm(A) * np.linalg.norm(true)
        cos.append(float(A @ true / n) if n > 0 else 0.0)
    return float(np.mean(cos)), float(np.std(cos))


def contiguity_study(on: bool, seeds, factor, noise, registry, root) -> str:
    """PG-RC with and without contiguity: trials, adoptions, and the fresh fitness they buy."""
    from pgrc.runs.journal import read_jsonl

    trials = adopted = iterations = 0
    fresh = []
    t = time.perf_counter()
    for seed in seeds:
        alg = AlgorithmConfig("pgrc", contiguity_threshold=0.75 if on else None)
        cfg = RunConfig(algorithm=alg, scenario=ScenarioConfig("synthetic", {"noise": noise}), strategies=PAPER,
                        extra_parameters=UNUSED, seed=seed, progress=False, budget=BudgetConfig(factor),
                        final=FinalConfig(repeats=10), sinks=["journal"])
        d = Path(root) / f"contiguity_{on}_{seed}"
        res = run(cfg, d, registry=registry)
        truth = res["ground_truth"]["strategies"]
        fresh += [s["fitness"] / truth[n]["fitness"] for n, s in res["strategies"].items()]
        for it in read_jsonl(d / "iterations.jsonl"):
            iterations += 1
            trials += len(it["cluster"])
            adopted += it["adopted"] is not None
    return (f"| pgrc contiguity {'on (T_c 0.75)' if on else 'off'} | {trials} | {adopted} of {iterations} iterations | "
            f"{statistics.median(fresh):.3f} | {time.perf_counter() - t:.1f} s |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--budget-factor", type=float, default=10.0)
    ap.add_argument("--noise", type=float, default=0.03, help="the synthetic world's per-experiment noise σ")
    ap.add_argument("--estimates", type=int, default=30, help="gradient estimates per CRN setting")
    args = ap.parse_args()
    registry = load_registry()
    seeds = list(range(args.seeds))
    print(f"synthetic world, noise {args.noise}, budget.factor {args.budget_factor}, {args.seeds} seeds × 5 strategies\n")
    print("| row | fresh fitness / optimum (median) | optimism (median) | worse than start | wall |")
    print("| --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as root:
        for label, alg, rule, conf, crn in rows():
            print(study(label, alg, rule, conf, crn, seeds, args.budget_factor, args.noise, registry, root), flush=True)
        print("\n| row | contiguity trials | adopted | fresh fitness / optimum (median over strategies × seeds) | wall |")
        print("| --- | --- | --- | --- | --- |")
        for on in (True, False):
            print(contiguity_study(on, seeds, args.budget_factor, args.noise, registry, root), flush=True)
    print("\n| common random numbers | cos(A, true gradient), mean ± std |")
    print("| --- | --- |")
    for crn in (False, True):
        m, s = gradient_spread(crn, args.noise, args.estimates, registry)
        print(f"| {'on' if crn else 'off'} | {m:.3f} ± {s:.3f} |")


if __name__ == "__main__":
    main()
