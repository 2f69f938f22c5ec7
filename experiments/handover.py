"""PG with and without ``selection.handover`` on the soccer world, paired by run seed.

    python experiments/handover.py --seeds 10 --workers 2              # 2 × 10 runs of the paper's protocol
    python experiments/handover.py --seeds 10 --reuse --runs outputs/reproduce   # reuse reproduce_paper's PG runs
    python experiments/handover.py --seeds 1 --budget-factor 1.2 --final-repeats 2 --repeats 1 --workers 1   # smoke

``selection.handover=true`` (docs/algorithm.md, "What a session returns") lets a chain's last
session start from ⁰X instead of the result of the layers before it, when ⁰X is better with
evidence on the same fresh seeds (the race's test). Both arms run ``experiment=paper`` with the same overrides as
``reproduce_paper.py``'s nominal runs (``pg-s{seed}`` in ``--runs``: the same names, so its runs
can be reused), the handover arm as ``pg-handover-s{seed}``. The table compares each strategy's
final fresh-seed fitness (``final.repeats`` seeds, the same for both arms of a seed), its gain
over ⁰X, how often it ends below ⁰X, and how often the last session started from ⁰X.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

from pgrc.commands.bench import Study, shared
from pgrc.stats import half_ci95

shared(__file__)  # experiments/_common.py, importable by name
from _common import compose, fmt, run_once  # noqa: E402


STUDY = Study(
    doc="PG with and without selection.handover on the soccer world, paired by run seed",
    smoke=["--seeds", "1", "--budget-factor", "1.2", "--final-repeats", "1", "--repeats", "1", "--workers", "2"],
    expect="last session started from ⁰X", seeds="--seeds", workers="--workers", out="--runs",
)


def table(off: dict, on: dict, strategies: list[str]) -> list[str]:
    seeds = sorted(set(off) & set(on))
    L = [f"PG with `selection.handover=true` against PG without, paired by run seed ({len(seeds)} seeds; final "
         "fresh-seed fitness):", "",
         "| strategy | off | on | mean difference | 95 % CI | on ahead | median gain over ⁰X off / on | "
         "below ⁰X off / on | last session started from ⁰X |",
         "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    gains = {"off": [], "on": []}
    for s in strategies:
        a = np.array([off[k]["strategies"][s]["fitness"] for k in seeds], float)
        b = np.array([on[k]["strategies"][s]["fitness"] for k in seeds], float)
        d = b - a
        g_off = [off[k]["strategies"][s]["gain"] for k in seeds]
        g_on = [on[k]["strategies"][s]["gain"] for k in seeds]
        gains["off"] += g_off
        gains["on"] += g_on
        below = [sum(bool(r[k]["strategies"][s].get("worse_than_start")) for k in seeds) for r in (off, on)]
        layer = str(len(on[seeds[0]]["strategies"][s]["behaviors"]))
        handed = [on[k]["strategies"][s]["layers"][layer].get("handover") for k in seeds]
        from_x0 = sum(h is not None and h["kept"] == "chain start" for h in handed)
        L.append(f"| {s} | {a.mean():.3f} | {b.mean():.3f} | {d.mean():+.3f} | ± {fmt(half_ci95(d))} | "
                 f"{int((d > 0).sum())}/{len(d)} | {100 * statistics.median(g_off):+.1f} % / "
                 f"{100 * statistics.median(g_on):+.1f} % | {below[0]} / {below[1]} | {from_x0}/{len(seeds)} |")
    L += ["", f"All strategies: median gain over ⁰X {100 * statistics.median(gains['off']):+.1f} % off, "
              f"{100 * statistics.median(gains['on']):+.1f} % on.", ""]
    return L


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--budget-factor", type=float, default=10.0)
    ap.add_argument("--final-repeats", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", type=Path, default=Path("outputs/reproduce"))
    ap.add_argument("--reuse", action="store_true", help="reuse finished run directories")
    args = ap.parse_args(argv)
    common = ["experiment=paper", f"budget.factor={args.budget_factor}", f"final.repeats={args.final_repeats}",
              "evaluator=process", f"evaluator.workers={args.workers}", f"repeats={args.repeats}", "algorithm=pg"]
    strategies = list(compose(["experiment=paper"]).strategies)
    off, on = {}, {}
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        off[seed] = run_once(f"pg-s{seed}", common + [f"seed={seed}"], args.runs, args.reuse)[1]
        on[seed] = run_once(f"pg-handover-s{seed}", common + [f"seed={seed}", "selection.handover=true"],
                            args.runs, args.reuse)[1]
    print("\n".join(table(off, on, strategies)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
