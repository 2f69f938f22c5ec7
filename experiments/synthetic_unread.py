"""Relevance on the synthetic world: the paper's experiment with 12 more kick parameters nothing reads.

    python experiments/synthetic_unread.py --seeds 10            # the issue's check (seeds 0–9)
    python experiments/synthetic_unread.py --seeds 10 --first 100 --rows pg pgrc pgrc-fixed pgrc-noexact pg-adaptive
    python experiments/synthetic_unread.py --seeds 1 --factor 2  # smoke

Rows, each the paper's protocol (``experiment=paper``: 2 experiments per evaluation, 10·k
evaluations per layer, final re-evaluation on 10 fresh seeds) on ``scenario=synthetic``:
  pg          PG with the 12 unread kick parameters (k = 36 at layer 3)
  pgrc        pgrc's PG-RC (relevance_rule=evidence, exact relevance, adaptive step) with them
  pgrc-fixed  the same with PG's fixed step η·ε
  pgrc-noexact  pgrc's PG-RC without exact relevance (no unread or inert freezing), fixed step
  pg-adaptive PG with pgrc's adaptive step
  pgrc-paper  the paper's PG-RC (T_r = 0.03, λ = 0.8) with them
  oracle      PG without them, at the budget factor that gives layer 3 the same evaluations
              (10·36/24 = 15; layers 1–2 get 1.5× too)
  oracle-10   PG without them at factor 10 (the same evaluations per parameter)
It prints the median final fitness (the best strategy re-evaluated, summed terms; optimum 3), its
IQR, the share of the unread parameters frozen in the layer-3 sessions, the shares of the
no-effect (unread included), weak and strong parameters frozen at the end of every session
(``layers.N.frozen_by``), and each row's paired Wilcoxon test against PG over the seeds (fitness as
a fraction of the optimum). The experiments share seeds within an iteration (pgrc's default
``common_random_numbers=true``), so exact relevance finds the inert parameters too.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from pgrc.api import run
from pgrc.config import AlgorithmConfig, BudgetConfig, FinalConfig, RunConfig
from pgrc.plugins import load_registry
from pgrc.presets import strategies
from pgrc.stats import wilcoxon

from pgrc.commands.bench import Study

STUDY = Study(
    doc="Relevance on the synthetic world: the paper's experiment with 12 more kick parameters nothing reads",
    smoke=["--seeds", "1", "--factor", "2", "--rows", "pg", "pgrc"], expect="unread frozen", seeds="--seeds",
)

PAPER = strategies("paper")
UNREAD = [{"name": f"unread_{i}", "low": 0.0, "high": 1.0, "init": 0.5} for i in range(12)]
BASE = [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]  # experiment=paper's 24th kick parameter
PAPER_RC = dict(relevance_threshold=0.03, forgetting=0.8, contiguity_threshold=0.75)
ROWS = {
    "pg": (AlgorithmConfig(name="pg"), True, 1.0),
    "pgrc": (AlgorithmConfig(name="pgrc", relevance_rule="evidence", **PAPER_RC), True, 1.0),
    "pgrc-fixed": (AlgorithmConfig(name="pgrc", relevance_rule="evidence", step_rule="fixed", **PAPER_RC), True, 1.0),
    "pgrc-noexact": (AlgorithmConfig(name="pgrc", relevance_rule="evidence", step_rule="fixed", relevance_unread=False,
                                     relevance_inert=False, **PAPER_RC), True, 1.0),
    "pg-adaptive": (AlgorithmConfig(name="pg", step_rule="adaptive"), True, 1.0),
    "pgrc-paper": (AlgorithmConfig(name="pgrc", relevance_rule="paper", step_rule="fixed", **PAPER_RC), True, 1.0),
    "oracle": (AlgorithmConfig(name="pg"), False, 36 / 24),
    "oracle-10": (AlgorithmConfig(name="pg"), False, 1.0),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--factor", type=float, default=10.0, help="budget factor (paper 10)")
    ap.add_argument("--first", type=int, default=0, help="the first seed (fresh seeds: e.g. 100)")
    ap.add_argument("--rows", nargs="*", default=list(ROWS))
    args = ap.parse_args()
    registry = load_registry()
    by_row: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as root:
        for name in args.rows:
            alg, unread, scale = ROWS[name]
            finals, frozen, total, t = [], 0, 0, time.perf_counter()
            kinds = {"no-effect": [0, 0], "weak": [0, 0], "strong": [0, 0]}
            for seed in range(args.first, args.first + args.seeds):
                extra = {"kick": BASE + (UNREAD if unread else [])}
                cfg = RunConfig(algorithm=alg, strategies=PAPER, extra_parameters=extra, seed=seed, progress=False,
                                repeats=2, budget=BudgetConfig(factor=args.factor * scale),
                                final=FinalConfig(repeats=10))
                res = run(cfg, Path(root) / f"{name}_{seed}", registry=registry)
                truth = res["ground_truth"]
                finals.append(res["best"]["fitness"] / truth["strategies"][res["best"]["strategy"]]["fitness"])
                for s in res["strategies"].values():
                    fr = set(s["layers"]["3"]["frozen"])
                    frozen += sum(f"kick.{p['name']}" in fr for p in UNREAD) if unread else 0
                    total += len(UNREAD) if unread else 0
                    for layer, entry in s["layers"].items():
                        group = {"1": "gait", "2": "control", "3": "kick"}[layer]
                        for n in (n for n in res["start"]["values"] if n.startswith(group + ".")):
                            kind = "no-effect" if n in truth["no_effect"] else "weak" if n in truth["weak"] else "strong"
                            kinds[kind][0] += n in entry.get("frozen_by", {})
                            kinds[kind][1] += 1
            by_row[name] = finals
            q = statistics.quantiles(finals, n=4) if len(finals) > 1 else [finals[0]] * 3
            share = f"{100 * frozen / total:.0f} %" if total else "–"
            ends = ", ".join(f"{k} {100 * a / b:.1f} % ({a}/{b})" for k, (a, b) in kinds.items() if b)
            print(f"{name:12s} final/optimum median {statistics.median(finals):.4f} [{q[0]:.4f}, {q[2]:.4f}] mean "
                  f"{statistics.mean(finals):.4f}  unread frozen (layer 3, ever) {share}  frozen at the end: {ends}  "
                  f"({time.perf_counter() - t:.0f} s, CPU {time.process_time():.0f} s so far)", flush=True)
    if "pg" in by_row:  # paired over the seeds, as the landscape bench
        for name, finals in by_row.items():
            if name != "pg":
                d = [a - b for a, b in zip(finals, by_row["pg"])]
                print(f"{name:12s} vs pg: paired Δ median {statistics.median(d):+.4f} mean {statistics.mean(d):+.4f} "
                      f"of the optimum, Wilcoxon p = {wilcoxon(d):.2g}")


if __name__ == "__main__":
    main()
