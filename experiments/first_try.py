"""Learning from the first try ⁰X: PG at ``experiment=learn``, its layering against the old one, PG-RC
against PG, the tuned start, and the demo — the figures of docs/reports/first_try.md.

    python experiments/first_try.py --seeds 10 --side-seeds 5 --runs outputs/first_try   # the study
    python experiments/first_try.py --seeds 10 --side-seeds 5 --runs outputs/first_try --reuse  # re-read
    pgrc-bench first_try --seeds 10 -- --runs outputs/first_try --reuse && pgrc-bench report first_try

Every learning run is experiments/learn_protocol.py's (a normal ``pgrc experiment=learn
evaluator=process evaluator.workers=2`` run; each result, its start and the best point known on the
run's own fresh final seeds, so every comparison is paired and every arm of one run seed has the same
fresh seeds). The arms, on run seeds 0.. (``--seeds`` for the first, ``--side-seeds`` for the others):

* **new**: PG from the first try with today's defaults (every layer learning and racing on whole
  chains, ``fitness.whole_chain=true``; the two-stage race; a chain's last session racing against its
  own start with ⁰X a challenger);
* **own**: the same with every layer on its own terms (``fitness.whole_chain=false``, the layering
  of the paper and of pgrc before 2026-12-25's second study);
* **old**: own terms with the race and layering before 2026-12-25 (``selection.race=all
  selection.incumbent=chain_start``);
* **lookahead**: own terms with the lower layers' races on whole chains (``selection.lookahead=true``);
* **pgrc**: PG-RC from the first try (today's defaults);
* **tuned**: PG from the tuned start (``start.from=tuned``).

Printed: each arm's learn_protocol table; for every arm the median gain over its start over all
(strategy, seed) pairs, each strategy's, the share worse than their start, the median share of the
gap to the best point known closed, the layering figures (chains a lower layer learned for, kept in
the result; layer races returning a learned point); PG-RC against PG (their mean over strategies
per run seed, and by how many evaluations PG-RC's mean learning curve reaches PG's final value per
strategy, the paper's "145 evaluations earlier"); and the demo (``pgrc seed=S``, seeds 0..
``--side-seeds``−1): its median gain over its start and its wall time.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import time
from pathlib import Path

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
import learn_protocol  # noqa: E402
from _common import evaluations_earlier, on_grid, session_curve  # noqa: E402

STUDY = Study(
    doc="Learning from the first try: PG's gains, the layering against the old one, PG-RC against PG, the demo",
    smoke=["--seeds", "1", "--side-seeds", "0", "--budget-factor", "1.2", "--final-repeats", "1"],
    expect="all pairs", seeds="--seeds", out="--runs",
)

OWN = ["fitness.whole_chain=false"]  # every layer on its own terms (before this study's layering)
OLD = OWN + ["selection.lookahead=false", "selection.race=all", "selection.incumbent=chain_start"]
ARMS = {"new": ("pg", []), "own": ("pg", OWN), "old": ("pg", OLD),
        "lookahead": ("pg", OWN + ["selection.lookahead=true"]), "pgrc": ("pgrc", []),
        "tuned": ("pg", ["start.from=tuned"]),
        "pgrc_fixed": ("pgrc", ["algorithm.step_rule=fixed"])}  # PG-RC with PG's fixed step (its default: adaptive)


def run_arm(arm: str, seeds: int, args) -> dict:
    algorithm, sets = ARMS[arm]
    argv = ["--experiment", "learn", "--algorithm", algorithm, "--seeds", str(seeds), "--workers", str(args.workers),
            "--out", str(args.runs), "--reuse", *[a for s in sets for a in ("--set", s)]]
    if args.budget_factor is not None:
        argv += ["--budget-factor", str(args.budget_factor)]
    if args.final_repeats is not None:
        argv += ["--final-repeats", str(args.final_repeats)]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        learn_protocol.main(argv)
    table = out.getvalue()
    print(f"\n## {arm}: {table[table.index(chr(10) + algorithm + ' at ') + 1:].rstrip()}" if f"\n{algorithm} at " in table
          else table)
    name = learn_protocol.label(argparse.Namespace(experiment="learn", algorithm=algorithm, set=sets))
    summary = json.loads((args.runs / f"summary-{name}.json").read_text())
    summary["name"] = name
    return summary


def figures(arm: str, summary: dict) -> None:
    rows = summary["rows"]
    pairs = [x for r in rows.values() for x in r]
    med = lambda xs: statistics.median(xs) if xs else float("nan")  # noqa: E731
    closed = [x["closed"] for x in pairs if x["closed"] is not None]
    per = ", ".join(f"{s} {med([x['gain'] for x in r]):+.1%}" for s, r in rows.items())
    learned = [x for x in pairs if x.get("lower_learned")]
    sessions = [c for x in pairs for c in (x.get("confirmed") or {}).values()]
    print(f"{arm:6} all pairs {len(pairs)}: median gain {med([x['gain'] for x in pairs]):+.1%} ({per}); worse than "
          f"start {sum(x['gain'] < 0 for x in pairs)}/{len(pairs)}; median gap to the best known closed {med(closed):+.0%}; "
          f"a lower layer learned for {len(learned)} chains, kept in {sum(x['lower_kept'] for x in learned)}; layer "
          f"races returning a learned point {sum(sessions)}/{len(sessions)}; wall per run median "
          f"{med(summary['walls']):.0f} s")


def pgrc_against_pg(runs: Path, pg: dict, pgrc: dict) -> None:
    seeds = sorted({x["seed"] for r in pgrc["rows"].values() for x in r} & {x["seed"] for r in pg["rows"].values() for x in r})
    if not seeds:
        return
    mean_f = {a: [statistics.mean(x["F"] for r in s["rows"].values() for x in r if x["seed"] == seed) for seed in seeds]
              for a, s in (("pg", pg), ("pgrc", pgrc))}
    diffs = [b - a for a, b in zip(mean_f["pg"], mean_f["pgrc"])]
    print(f"PG-RC − PG, the mean over the strategies per run seed ({len(seeds)} seeds): mean {statistics.mean(diffs):+.3f} "
          f"(PG {statistics.mean(mean_f['pg']):.3f}, PG-RC {statistics.mean(mean_f['pgrc']):.3f}); "
          f"PG-RC ahead on {sum(d > 0 for d in diffs)} of {len(seeds)}")
    strategies = list(pg["rows"])
    means = {}
    for alg, s in (("pg", pg), ("pgrc", pgrc)):
        for st in strategies:
            curves = [session_curve(runs / f"{s['name']}-s{seed}", st) for seed in seeds]
            grid, rows = on_grid(curves)
            means[(alg, st)] = (grid, rows.mean(axis=0))
    ahead = evaluations_earlier(means, strategies)
    print("evaluations by which PG-RC's mean learning curve reaches PG's final value sooner (the paper: 145): "
          + ", ".join(f"{s} {v if v is not None else 'never'}" for s, v in ahead.items())
          + f"; sooner on {sum(v is not None and v > 0 for v in ahead.values())} of {len(ahead)}")


def demo(runs: Path, seeds: int) -> None:
    from _common import compose
    from pgrc.api import run

    from _common import result_keys
    from pgrc.config import as_plain

    gains, walls = [], []
    same = result_keys(as_plain(compose([]))) == result_keys(as_plain(compose(["experiment=learn", "algorithm=pgrc"])))
    if same:
        print("demo: `pgrc` composes to `pgrc experiment=learn algorithm=pgrc` (the evaluator aside, which no result "
              "depends on): its runs are the pgrc arm's")
    for seed in range(seeds):
        d = runs / (f"learn-pgrc-s{seed}" if same else f"demo-s{seed}")
        if not (d / "results.json").is_file():
            cfg = compose([f"seed={seed}"])
            cfg.progress, cfg.sinks = False, [s for s in cfg.sinks if s != "rerun"]
            t0 = time.perf_counter()
            run(cfg, d)
            print(f"    demo seed {seed}: {time.perf_counter() - t0:.0f} s", flush=True)
        res = json.loads((d / "results.json").read_text())
        walls.append(res.get("wall_time") or 0.0)
        gains += [s["fitness"] / s["start_fitness"] - 1 for s in res["strategies"].values()]
    if gains:
        print(f"demo (pgrc seed=0..{seeds - 1}): median gain over its start {statistics.median(gains):+.1%} over "
              f"{len(gains)} (strategy, seed) pairs, {sum(g < 0 for g in gains)} worse; wall per run median "
              f"{statistics.median(walls):.0f} s")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=10, help="run seeds of the new arm")
    ap.add_argument("--side-seeds", type=int, default=5, help="run seeds of the other arms and of the demo")
    ap.add_argument("--arms", default="new,own,old,lookahead,pgrc,tuned,pgrc_fixed")
    ap.add_argument("--arm-seeds", default="", help="run seeds of single arms, e.g. old=4,pgrc=2 (else --side-seeds)")
    ap.add_argument("--demo-seeds", type=int, default=None, help="run seeds of the demo (default: --side-seeds)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--budget-factor", type=float, default=None, help="default: the preset's (10)")
    ap.add_argument("--final-repeats", type=int, default=None, help="default: the preset's (10)")
    ap.add_argument("--runs", type=Path, default=Path("outputs/first_try"))
    ap.add_argument("--reuse", action="store_true", help="(the runs under --runs are always reused)")
    args = ap.parse_args(argv)
    arms = [a.strip() for a in args.arms.split(",") if a.strip()]
    unknown = sorted(set(arms) - set(ARMS))
    if unknown:
        ap.error(f"--arms: unknown {', '.join(unknown)}; valid: {', '.join(ARMS)}")
    try:
        arm_seeds = {k.strip(): int(v) for k, v in (x.split("=") for x in args.arm_seeds.split(",") if x.strip())}
    except ValueError:
        ap.error(f"--arm-seeds={args.arm_seeds!r}: need ARM=N,... (e.g. old=4,pgrc=2)")
    if set(arm_seeds) - set(ARMS):
        ap.error(f"--arm-seeds: unknown arm {', '.join(sorted(set(arm_seeds) - set(ARMS)))}; valid: {', '.join(ARMS)}")
    summaries = {}
    for arm in arms:
        n = arm_seeds.get(arm, args.seeds if arm == "new" else args.side_seeds)
        if n > 0:
            summaries[arm] = run_arm(arm, n, args)
    print("\n## Figures")
    for arm, s in summaries.items():
        figures(arm, s)
    if "new" in summaries and "pgrc" in summaries:
        pgrc_against_pg(args.runs, summaries["new"], summaries["pgrc"])
    demo(args.runs, args.side_seeds if args.demo_seeds is None else args.demo_seeds)


if __name__ == "__main__":
    main()
