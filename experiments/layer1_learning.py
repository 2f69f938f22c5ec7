"""Layer 1 on the soccer world: PG and PG-RC learn the gait at the paper's budget.

    python experiments/layer1_learning.py [--seed 0] [--workers 2]
    python experiments/layer1_learning.py --budget-factor 1 --fresh 1 --repeats 1 --workers 1  # a smoke run

Runs the paper's two layer-1 sessions (fast_approach for S1–S3, aligning_approach for S4–S5;
11 gait parameters, 110 evaluations each, 2 experiments per evaluation) with PG and with PG-RC,
then prints, per algorithm and session: f_WG of the default gait and of the learned gait, both
re-evaluated on 10 fresh seeds, and the forward walking speed of each gait on 10 fresh seeds.
``--budget-factor``, ``--repeats`` and ``--fresh`` shrink it for a smoke run.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, EvaluatorConfig, FinalConfig, RunConfig, ScenarioConfig
from pgrc.params import split_groups
from pgrc_plugins.soccer.gait import default_gait
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.world import CONTROL_DT

from pgrc.commands.bench import Study

STUDY = Study(
    doc="Layer 1 on the soccer world: PG and PG-RC learn the gait at the paper's budget",
    smoke=["--budget-factor", "1", "--fresh", "1", "--repeats", "1", "--workers", "2"], expect="f_WG default",
    seeds="--fresh", workers="--workers",
)

LAYER1 = {"S1-S3": ["fast_approach"], "S4-S5": ["aligning_approach"]}
ALGORITHMS = {
    "pg": AlgorithmConfig(name="pg"),
    "pgrc": AlgorithmConfig(name="pgrc", relevance_threshold=0.03, forgetting=0.8, contiguity_threshold=0.75),
}
FRESH = range(10_000, 10_010)


def forward_speed(scenario: AttackLeft, gait: dict[str, float], seed: int, seconds: float = 4.0) -> float:
    """m/s walking straight ahead (command vx = 1) after a 0.5 s start-up; nan on a fall."""
    world = scenario.reset_world({"gait": gait}, np.random.default_rng(seed))
    world.walk(1.0, 0.0, 0.0)
    start = None
    for k in range(int(seconds / CONTROL_DT)):
        world.tick()
        if k == int(0.5 / CONTROL_DT):
            start = (*world.robot_pose()[:2], world.time)
        if world.fallen:
            return math.nan
    x, y, _ = world.robot_pose()
    return math.hypot(x - start[0], y - start[1]) / (world.time - start[2])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--budget-factor", type=float, default=10.0, help="evaluations per parameter (paper 10)")
    ap.add_argument("--repeats", type=int, default=2, help="experiments per evaluation (paper 2)")
    ap.add_argument("--fresh", type=int, default=len(FRESH), help="fresh seeds for re-evaluation and speeds")
    args = ap.parse_args()
    fresh = FRESH[: args.fresh]
    budget, repeats = BudgetConfig(factor=args.budget_factor), args.repeats
    scenario = AttackLeft()
    default = default_gait()
    v0 = [forward_speed(scenario, default, s) for s in fresh]
    print(f"default gait: forward {np.nanmean(v0):.3f} m/s on {len(fresh)} fresh seeds (falls {int(np.isnan(v0).sum())})")
    evaluator = EvaluatorConfig(name="process", workers=args.workers) if args.workers > 1 else EvaluatorConfig()
    with tempfile.TemporaryDirectory() as root:
        for name, alg in ALGORITHMS.items():
            cfg = RunConfig(algorithm=alg, scenario=ScenarioConfig(name="attack_left"), strategies=LAYER1,
                            seed=args.seed, evaluator=evaluator, final=FinalConfig(repeats=len(fresh)), progress=False,
                            budget=budget, repeats=repeats)
            t = time.perf_counter()
            res = run(cfg, Path(root) / name)
            wall = time.perf_counter() - t
            # the default gait, re-evaluated through the same scenario and seeds as the final one
            cfg0 = RunConfig(algorithm=alg, scenario=ScenarioConfig(name="attack_left"), strategies=LAYER1,
                             seed=args.seed, evaluator=evaluator, final=FinalConfig(repeats=len(fresh)),
                             progress=False, layers=[], budget=budget, repeats=repeats)  # learn nothing: only the start point
            res0 = run(cfg0, Path(root) / f"{name}_default")
            print(f"\n{name}: {res['evaluations']} evaluations, {res['experiments']} experiments, {wall:.0f} s "
                  f"({args.workers} worker(s))")
            for sname, s in res["strategies"].items():
                gait = split_groups(s["params"])["gait"]
                v = [forward_speed(scenario, gait, seed) for seed in fresh]
                layer = s["layers"]["1"]
                print(f"  {sname:6s} f_WG default {res0['strategies'][sname]['fitness']:.3f} → learned "
                      f"{s['fitness']:.3f} ± {s['reevaluation']['std']:.3f}   forward {np.nanmean(v0):.3f} → "
                      f"{np.nanmean(v):.3f} m/s (falls {int(np.isnan(v).sum())})   evaluations {layer['evaluations']}, "
                      f"frozen {len(layer['frozen'])}/11, stop: {layer['stop']}")


if __name__ == "__main__":
    main()
