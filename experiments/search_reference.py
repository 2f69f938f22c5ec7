"""Search the soccer world's reference kick (``start.from=reference``) with pgrc's CMA-ES.

    python experiments/search_reference.py                                   # budget 60·k per session
    python experiments/search_reference.py --budget-factor 2 --fresh 2 --out /tmp/ref   # a smoke run

The reference start is the best kick known (``groups_attack.KICK_REFERENCE_DEG`` and
``KICK_REFERENCE_HOLDS``): reports measure how much of the gap from ⁰X to it learning closes. This
script regenerates it: a normal pgrc run (``algorithm=cmaes``, layer 3 only, from ⁰X, common random
numbers, 2 experiments per evaluation) for each strategy of ``--strategies`` (one CMA-ES session
each, ``--budget-factor``·24 evaluations), then every session's result and ⁰X on ``--fresh`` fresh
seeds on all five strategies. The result with the best mean F over the five strategies is printed
as the two dicts to paste into ``groups_attack.py`` (degrees and seconds, rounded to 0.01), clipped
to the windows (a CMA-ES point is inside them already).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
from _common import Evaluate, compose, run_once, start_values, summarize  # noqa: E402


STUDY = Study(
    doc="Search the soccer world's reference kick (start.from=reference) with pgrc's CMA-ES",
    smoke=["--budget-factor", "0.7", "--fresh", "1", "--workers", "2"], expect="KICK_REFERENCE_DEG",
    seeds="--fresh", workers="--workers", out="--out",
)

FRESH_FIRST = 70_000  # the fresh seeds that compare the results (never a learning run's)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--strategies", default="S1,S4", help="one CMA-ES session per strategy (B5's chains)")
    ap.add_argument("--budget-factor", type=float, default=60.0, help="evaluations per kick parameter (24)")
    ap.add_argument("--fresh", type=int, default=40, help="fresh seeds per strategy comparing the results")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("outputs/search_reference"))
    args = ap.parse_args(argv)
    names = [s.strip() for s in args.strategies.split(",") if s.strip()]
    base = compose(["experiment=learn"])
    unknown = [s for s in names if s not in base.strategies]
    if unknown or not names:
        sys.exit(f"search_reference: --strategies {args.strategies!r}: unknown {unknown}; known: {', '.join(base.strategies)}")
    strategies = {s: base.strategies[s] for s in names}
    overrides = ["experiment=learn", "algorithm=cmaes", "layers=[3]", f"budget.factor={args.budget_factor}",
                 f"seed={args.seed}", "final.repeats=0", "evaluator=process", f"evaluator.workers={args.workers}",
                 "strategies=paper"]
    results = {}
    for s in names:
        keep = [f"~strategies.{o}" for o in base.strategies if o != s]
        _, res = run_once(f"cmaes-{s}-s{args.seed}", overrides + keep, args.out, reuse=True)
        results[s] = {k: v for k, v in res["strategies"][s]["params"].items() if k.startswith("kick.")}
    x0 = start_values(compose(["experiment=learn"]), "default")
    ev = Evaluate("attack_left", {}, args.workers)
    fresh = [FRESH_FIRST + i for i in range(args.fresh)]
    table = {}
    try:
        for label, kick in [("⁰X", {}), *((f"CMA-ES on {s}", k) for s, k in results.items())]:
            point = {**x0, **kick}
            table[label] = (kick, {s: summarize(ev(chain, point, fresh)) for s, chain in base.strategies.items()})
    finally:
        ev.close()
    print(f"mean F on {args.fresh} fresh seeds ({FRESH_FIRST}…):")
    for label, (_, rows) in table.items():
        mean = np.mean([r["F"] for r in rows.values()])
        print(f"  {label:14} " + "  ".join(f"{s} {r['F']:.3f} (f_BK {r['f_BK']:.3f}, goals {r['goals']})" for s, r in rows.items())
              + f"  mean {mean:.3f}")
    best = max((k for k in table if k != "⁰X"), key=lambda k: np.mean([r["F"] for r in table[k][1].values()]))
    kick = table[best][0]
    deg = {k: {j: round(math.degrees(kick[f"kick.k{k}_{j}"]), 2)
               for j in ("tilt1", "pan", "tilt2", "fl_j1", "fl_j3", "fr_j1", "fr_j3")} for k in (1, 2, 3)}
    holds = {h: round(kick[f"kick.{h}"], 4) for h in ("hold_1", "hold_2")}
    print(f"best: {best}\nKICK_REFERENCE_DEG = {json.dumps(deg)}\nKICK_REFERENCE_HOLDS = {json.dumps(holds)}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "reference.json").write_text(json.dumps({"best": best, "deg": deg, "holds": holds, "table": {
        k: {s: r for s, r in rows.items()} for k, (_, rows) in table.items()}}, indent=1))


if __name__ == "__main__":
    main()
