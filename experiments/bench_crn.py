"""Common random numbers on the soccer world: the spread of PG's gradient estimate, and its cost.

    python experiments/bench_crn.py                      # 12 estimates per setting, S4's layer-3 start
    python experiments/bench_crn.py --estimates 2 --repeats 1   # a smoke run

At a strategy's layer-3 start (the hand-tuned ⁰X, the paper's 24 kick parameters), PG's gradient
estimate A (one iteration: Λ·k policies, 2 experiments each, the paper's protocol) is drawn
``--estimates`` times with ``common_random_numbers`` off (every policy its own seeds) and on (the
policies of an iteration share their seeds). The soccer world has no known gradient, so the spread
is measured by the agreement of independent estimates: the mean cosine between pairs of them
(1 = every estimate points the same way; it estimates |A|² / (|A|² + noise)) and the median, over
parameters, of each component's standard deviation over its mean |A_j|. The CPU time per
estimate shows what the prefix cache (``SpeedSettings.prefix``) makes of shared seeds.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time

import numpy as np

from pgrc.evaluation.experiment import ExperimentRunner, Job, RunnerSpec
from pgrc.optimizers import PG
from pgrc.params import Parameter, ParameterGroup, ParameterSpace
from pgrc.plugins import load_registry
from pgrc.presets import strategies
from pgrc.runs.records import experiment_seed

from pgrc.commands.bench import Study

STUDY = Study(
    doc="Common random numbers on the soccer world: the spread of PG's gradient estimate, and its cost",
    smoke=["--estimates", "2", "--repeats", "1"], expect="pairwise cosine",  # one experiment per policy: half the work
)

UNUSED = {"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}


def estimates(crn: bool, n: int, strategy: str, repeats: int, registry) -> tuple[np.ndarray, float]:
    chain = tuple(strategies("paper")[strategy])
    groups = [registry.group(g, "soccer") for g in ("gait", "control", "kick")]
    kick = groups[2]
    groups[2] = ParameterGroup(kick.name, kick.world, kick.parameters + (Parameter(**UNUSED),), kick.doc)  # θ_BK,24
    space = ParameterSpace.from_groups(groups)
    runner = ExperimentRunner(RunnerSpec("attack_left", {}), registry)
    weights = {"approach": 1.0, "control": 1.0, "kick": 1.0}
    learn = np.array([name.startswith("kick.") for name in space.names])
    x0 = space.init_unit()
    out = []
    cpu = time.process_time()
    for it in range(n):
        opt = PG(x0, space.eps, learn, np.random.default_rng(it))
        fit, pts = [], opt.ask()
        for k, x in enumerate(pts):
            seeds = [experiment_seed(0, 3, 0, it, "policy", 0 if crn else k, r) for r in range(repeats)]
            fit.append(float(np.mean([runner.run(Job(chain, space.as_dict(x), weights, s)).fitness for s in seeds])))
        out.append(opt.tell(pts, fit).gradient[learn])
    return np.array(out), (time.process_time() - cpu) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--estimates", type=int, default=12)
    ap.add_argument("--strategy", default="S4")
    ap.add_argument("--repeats", type=int, default=2, help="experiments per policy (paper 2)")
    args = ap.parse_args()
    registry = load_registry()
    print(f"soccer world (attack_left), {args.strategy}'s layer-3 start, {args.estimates} PG gradient estimates per setting, "
          f"{args.repeats} experiments per policy\n")
    print("| common_random_numbers | mean pairwise cosine | median std_j / mean abs A_j | CPU s per estimate |")
    print("| --- | --- | --- | --- |")
    for crn in (False, True):
        A, cpu = estimates(crn, args.estimates, args.strategy, args.repeats, registry)
        cos = [float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) for a, b in itertools.combinations(A, 2)
               if np.linalg.norm(a) > 0 and np.linalg.norm(b) > 0]
        rel = A.std(axis=0) / np.maximum(np.abs(A).mean(axis=0), 1e-12)
        print(f"| {'on' if crn else 'off'} | {statistics.fmean(cos) if cos else float('nan'):.3f} | "
              f"{float(np.median(rel)):.2f} | {cpu:.2f} |", flush=True)


if __name__ == "__main__":
    main()
