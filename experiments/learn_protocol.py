"""PG (or any algorithm) at a protocol preset, over run seeds: its gains over ⁰X and the gap it closes.

    python experiments/learn_protocol.py --experiment learn --seeds 10          # pgrc's protocol
    python experiments/learn_protocol.py --experiment paper --seeds 10          # the paper's
    python experiments/learn_protocol.py --experiment learn --seeds 1 --budget-factor 1.2 \\
        --final-repeats 2 --out /tmp/lp                                          # a smoke run

Each run is a normal pgrc run (``pgrc experiment=E algorithm=A seed=S evaluator=process``, its
directory under ``--out``). Its result per strategy is re-evaluated on the run's own final seeds
(``final.repeats`` fresh seeds, ``pgrc.learning.learner``'s), and ⁰X (``start.from=default``) and the
reference kick (``start.from=reference``) are evaluated on the same seeds, so every comparison is
paired. Printed: per strategy the median gain F/F(⁰X) − 1 over the run seeds, the share of runs
worse than their start, the share of the gap from ⁰X to the reference that the result closes
((F − F(⁰X)) / (F(ref) − F(⁰X)), per run, median), and over all (strategy, seed) pairs the median
gain and the share worse; the wall time of each run (``--workers`` workers; on a shared machine an
upper bound). ``--reuse`` keeps finished runs. Figures go to ``--out``/summary.json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from pgrc.commands.bench import Study, shared
from pgrc.runs.records import experiment_seed

shared(__file__)  # experiments/_common.py, importable by name
from _common import Evaluate, compose, run_once, start_values, summarize  # noqa: E402


STUDY = Study(
    doc="PG (or any algorithm) at a protocol preset, over run seeds: its gains over the start and the gap it closes",
    smoke=["--seeds", "1", "--budget-factor", "1.2", "--final-repeats", "1", "--workers", "2"],  # 1.2: the least
    expect="(strategy, seed) pairs", seeds="--seeds", workers="--workers", out="--out",
)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--experiment", default="learn", help="the preset: learn | paper | ...")
    ap.add_argument("--algorithm", default="pg")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--budget-factor", type=float, default=None, help="default: the preset's (10)")
    ap.add_argument("--final-repeats", type=int, default=None, help="default: the preset's (10)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], help="another override (repeatable)")
    ap.add_argument("--out", type=Path, default=Path("outputs/learn_protocol"))
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--reference", default="best",
                    help="the point the gap is measured to: a named start; 'best' is each strategy's best_<S> "
                         "(the best point known, docs/soccer-world.md) where the world has it, else 'reference'")
    args = ap.parse_args(argv)
    overrides = [f"experiment={args.experiment}", f"algorithm={args.algorithm}", "evaluator=process",
                 f"evaluator.workers={args.workers}", *args.set]
    if args.budget_factor is not None:
        overrides.append(f"budget.factor={args.budget_factor}")
    if args.final_repeats is not None:
        overrides.append(f"final.repeats={args.final_repeats}")
    base = compose(overrides)
    strategies = list(base.strategies)
    name = label(args)
    walls, rows = [], {s: [] for s in strategies}
    start_name = base.start.from_ or "default"  # the runs' own start (--set start.from=tuned)
    x0 = start_values(compose(overrides), start_name)
    refs = {s: start_values(compose(overrides), _reference(args.reference, s, base)) for s in strategies}
    ev = Evaluate("attack_left", {}, args.workers)
    try:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            t0 = time.perf_counter()
            run_dir, res = run_once(f"{name}-s{seed}", overrides + [f"seed={seed}"], args.out, args.reuse)
            walls.append(res.get("wall_time") or time.perf_counter() - t0)
            cache_path = run_dir / "starts_on_final_seeds.json"
            cache = json.loads(cache_path.read_text()) if cache_path.is_file() else {}
            for si, s in enumerate(strategies):
                e = res["strategies"][s]
                if e.get("reevaluation") is None:
                    continue
                n = len(e["reevaluation"]["experiments"])
                fs = [experiment_seed(res["seed"], 0, si, 0, "final", 0, r) for r in range(n)]
                ref_name = _reference(args.reference, s, base)
                for which, point in ((start_name, x0), (ref_name, refs[s])):
                    key, digest = f"{s}:{which}", _digest(point)
                    known = cache.setdefault("points", {}).get(key)  # the point the entry was evaluated at
                    # an entry older than the record of its point stands for the run's own start only
                    legacy = known is None and which == start_name and _same_point(point, (res.get("start") or {}).get("values"))
                    if key not in cache or not (known == digest or legacy):  # a named start may change (best_S1 ...)
                        cache[key] = ev(base.strategies[s], point, fs)
                    cache["points"][key] = digest
                learned = summarize(e["reevaluation"]["experiments"])
                st, rf = summarize(cache[f"{s}:{start_name}"]), summarize(cache[f"{s}:{ref_name}"])
                gap = rf["F"] - st["F"]
                rows[s].append({"seed": seed, "F": learned["F"], "start": st["F"], "reference": rf["F"],
                                "gain": learned["F"] / st["F"] - 1.0,
                                "closed": (learned["F"] - st["F"]) / gap if abs(gap) > 1e-9 else None,
                                "goals": learned["goals"], "start_goals": st["goals"], "n": n,
                                **_layering(res, s)})
            cache_path.write_text(json.dumps(cache))
    finally:
        ev.close()
    report(args, strategies, rows, walls)


def _digest(point: dict[str, float]) -> str:
    """A short fingerprint of a point's raw values (a cache entry is valid for that point only)."""
    import hashlib

    return hashlib.sha256(json.dumps(sorted(point.items())).encode()).hexdigest()[:16]


def _same_point(point: dict[str, float], values: dict[str, float] | None) -> bool:
    return bool(values) and all(abs(point.get(n, v) - v) <= 1e-12 for n, v in values.items())


def label(args) -> str:
    """The runs' name: the preset, the algorithm and the other overrides (run directories NAME-sSEED)."""
    return f"{args.experiment}-{args.algorithm}" + "".join(f"-{s.replace('=', '').replace('.', '')}" for s in args.set)


def _reference(name: str, strategy: str, cfg) -> str:
    """The named start the gap is measured to, for one strategy."""
    if name != "best":
        return name
    from pgrc_plugins.soccer.groups_attack import named_starts  # the study is the soccer world's

    return f"best_{strategy}" if f"best_{strategy}" in named_starts() else "reference"


def _layering(res: dict, strategy: str) -> dict:
    """What the layers did for one strategy of one run: per learned session whether its race
    returned a learned point (not its incumbent), whether a lower layer (1, 2) did, and whether the
    strategy's result keeps it (its lower groups differ from the run's start)."""
    layers = res["strategies"][strategy]["layers"]
    confirmed = {k: any(c["chosen"] and i > 0 for i, c in enumerate(v.get("race") or [])) for k, v in layers.items()
                 if v.get("race")}
    start = (res.get("start") or {}).get("values") or {}
    params = res["strategies"][strategy].get("params") or {}
    lower = [g for g in ("gait", "control")]
    kept = any(abs(v - start[n]) > 1e-12 for n, v in params.items() if n.split(".")[0] in lower and n in start)
    return {"confirmed": confirmed, "lower_learned": any(confirmed.get(k) for k in ("1", "2")), "lower_kept": kept}


def report(args, strategies, rows, walls) -> None:
    print(f"\n{args.algorithm} at experiment={args.experiment}{' ' + ' '.join(args.set) if args.set else ''}, "
          f"{args.seeds} run seeds from {args.first_seed}:")
    print("| strategy | median F | median F(⁰X) | median F(best) | median gain | worse than start | median gap closed | goals (learned / ⁰X) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    med = lambda xs: statistics.median(xs) if xs else float("nan")  # noqa: E731
    for s in strategies:
        r = rows[s]
        closed = [x["closed"] for x in r if x["closed"] is not None]
        print(f"| {s} | {med([x['F'] for x in r]):.3f} | {med([x['start'] for x in r]):.3f} | {med([x['reference'] for x in r]):.3f} "
              f"| {med([x['gain'] for x in r]):+.1%} | {sum(x['gain'] < 0 for x in r)}/{len(r)} | {med(closed):+.0%} "
              f"| {sum(x['goals'] for x in r)} / {sum(x['start_goals'] for x in r)} of {sum(x['n'] for x in r)} |")
    pairs = [x for s in strategies for x in rows[s]]
    print(f"all {len(pairs)} (strategy, seed) pairs: median gain {med([x['gain'] for x in pairs]):+.1%}, "
          f"worse than start {sum(x['gain'] < 0 for x in pairs) / max(1, len(pairs)):.0%}, median gap closed "
          f"{med([x['closed'] for x in pairs if x['closed'] is not None]):+.0%}")
    learned = [x for x in pairs if x.get("lower_learned")]
    sessions = [c for x in pairs for c in (x.get("confirmed") or {}).values()]
    print(f"layering: a lower layer (1-2) returned a learned point for {len(learned)} of {len(pairs)} chains; the "
          f"result keeps a lower layer's values in {sum(x['lower_kept'] for x in learned)} of them; of the "
          f"strategies' layer races {sum(sessions)} of {len(sessions)} returned a learned point (a challenger)")
    print(f"wall time per run: median {med(walls):.1f} s (min {min(walls):.1f}, max {max(walls):.1f}; "
          f"{args.workers} workers, a shared machine: upper bounds)")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"summary-{label(args)}.json").write_text(
        json.dumps({"rows": rows, "walls": walls, "args": {k: str(v) for k, v in vars(args).items()}}, indent=1))


if __name__ == "__main__":
    main()
