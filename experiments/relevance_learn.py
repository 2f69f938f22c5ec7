"""PG-RC against PG at ``experiment=learn``: what relevance freezes, what it costs, what it carries.

    python experiments/learn_protocol.py --experiment learn --algorithm pg --seeds 10 --out outputs/lp
    python experiments/learn_protocol.py --experiment learn --algorithm pgrc --seeds 10 --out outputs/lp
    python experiments/kick_learnability.py --strategy S4 --out outputs/kl    # and --strategy S1
    python experiments/relevance_learn.py --runs outputs/lp --study outputs/kl --seeds 10 --shifted
    python experiments/relevance_learn.py --smoke --runs /tmp/rl      # seconds: tiny runs of both arms first

It reads the runs ``learn-pg-s{seed}`` and ``learn-pgrc-s{seed}`` that learn_protocol.py writes
(the same run seeds, so each strategy's result is re-evaluated on the same fresh seeds in both
arms) and the learnability study's ``<strategy>.json`` (which kick parameters are inert at ⁰X, and
which have |t| > 3 at ε on 70 common seeds). Printed, per strategy:

1. **What PG-RC froze**: the session's iteration at which θ_BK,24 (``kick.unused``) was first out
   of the session (``iterations.jsonl``'s ``frozen``; 1 = from the first iteration on),
   how often each inert parameter of the study was frozen at the session's end
   (``layers.3.frozen_by``) and how often a parameter with |t| > 3 was frozen, and where the
   evidence came from (unread, inert, evidence).
2. **What it costs or gains**: PG-RC − PG paired by run seed on the run's fresh seeds (mean, the
   95 % interval of the mean over seeds, Wilcoxon p), and the layer-3 evaluations by which PG-RC's
   mean curve of center fitness reaches PG's final value sooner (positive: PG-RC leads).
3. **With ``--shifted``, the Fig. 7 analog**: from each PG-RC run's S4 result and frozen set
   (``start.from=RUN:S4``), both algorithms learn layer 3 in ``scenario=attack_left_shifted`` at
   ``experiment=robot``'s protocol (120 evaluations of 2 experiments, no common random numbers, the
   race's budget of 12), the process evaluator standing in for the robot and ``final.repeats``
   fresh seeds scoring the result and the transferred start alike: PG-RC − PG, and each arm's
   gain over the transferred start (mean, 95 % interval over runs).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from pgrc.commands.bench import Study, shared
from pgrc.runs.journal import read_jsonl
from pgrc.stats import mean_ci95, wilcoxon

shared(__file__)  # experiments/_common.py, importable by name
from _common import evaluations_earlier, on_grid, run_once, session_curve  # noqa: E402


STUDY = Study(
    doc="PG-RC against PG at experiment=learn: what relevance freezes, what it costs, what it carries",
    smoke=["--smoke", "--workers", "2", "--runs", "outputs/relevance_learn"],
    expect="gain over the transferred start", seeds="--seeds", workers="--workers",
)

UNUSED = "kick.unused"


def first_out(run_dir: Path, session: str, name: str) -> int | None:
    """The first layer-3 iteration of ``session`` whose record has ``name`` out of the session."""
    for r in read_jsonl(run_dir / "iterations.jsonl"):
        if r["layer"] == 3 and r["session"] == session and name in r["frozen"]:
            return int(r["iteration"])
    return None


def lead(pg_dirs: list[Path], rc_dirs: list[Path], strategy: str) -> int | None:
    """Layer-3 evaluations by which PG-RC's mean center curve reaches PG's final mean value sooner."""
    means = {}
    for alg, dirs in (("pg", pg_dirs), ("pgrc", rc_dirs)):
        grid, rows = on_grid([session_curve(d, strategy, (3,)) for d in dirs])
        means[(alg, strategy)] = (grid, rows.mean(axis=0))
    return evaluations_earlier(means, [strategy])[strategy]


def study_lists(study: Path, strategy: str) -> tuple[list[str] | None, list[str] | None]:
    path = study / f"{strategy}.json"
    if not path.is_file():
        return None, None
    effects = json.loads(path.read_text())["effects"]
    return ([f"kick.{e['name']}" for e in effects if e["inert"]],
            [f"kick.{e['name']}" for e in effects if abs(e["t"]) > 3])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=Path("outputs/learn_protocol"), help="learn_protocol.py's --out")
    ap.add_argument("--study", type=Path, default=Path("outputs/kick_learnability"), help="kick_learnability.py's --out")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--shifted", action="store_true", help="also the shifted world from each PG-RC run's S4 result")
    ap.add_argument("--shifted-factor", type=float, default=5.0, help="budget.factor there (5: 120 evaluations)")
    ap.add_argument("--shifted-repeats", type=int, default=10, help="fresh seeds scoring result and start there")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reuse", action="store_true", help="keep finished shifted runs")
    ap.add_argument("--smoke", action="store_true", help="first tiny learn_protocol runs of both arms (seed 0) into --runs")
    args = ap.parse_args(argv)
    if args.smoke:
        import learn_protocol

        for alg in ("pg", "pgrc"):
            learn_protocol.main(["--algorithm", alg, "--seeds", "1", "--budget-factor", "1.2", "--final-repeats", "1",
                                 "--workers", str(args.workers), "--out", str(args.runs), "--reuse"])
        args.seeds, args.first_seed, args.shifted = 1, 0, True
        args.shifted_factor, args.shifted_repeats = 1.2, 2  # 1.2: the least budget that learns
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    runs = {a: [(args.runs / f"learn-{a}-s{s}", json.loads((args.runs / f"learn-{a}-s{s}" / "results.json").read_text()))
                for s in seeds] for a in ("pg", "pgrc")}
    strategies = list(runs["pg"][0][1]["strategies"])
    out: dict = {"seeds": seeds, "strategies": {}}
    print(f"PG-RC (algorithm=pgrc) against PG at experiment=learn, run seeds {seeds[0]}–{seeds[-1]}")
    print("| strategy | θ_BK,24 out at iteration (median, max; ≤ 3 in) | inert frozen at the end | |t| > 3 frozen "
          "| frozen at the end, by evidence (mean per session) | PG-RC − PG (95 %) | Wilcoxon p | lead (evaluations) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    all_d = []
    for s in strategies:
        its, inert_hits, strong_hits, kinds = [], {}, [0, 0], {}
        inert, strong = study_lists(args.study, s)
        for run_dir, res in runs["pgrc"]:
            layer = res["strategies"][s]["layers"]["3"]
            it = first_out(run_dir, layer["session"], UNUSED)
            its.append(999 if it is None else it)
            by = layer.get("frozen_by", {})
            for name, why in by.items():
                kinds[why.split(" ")[0]] = kinds.get(why.split(" ")[0], 0) + 1
            for name in inert or []:
                inert_hits.setdefault(name, 0)
                inert_hits[name] += name in by
            for name in strong or []:
                strong_hits[0] += name in by
                strong_hits[1] += 1
        d = [rc["strategies"][s]["reevaluation"]["fitness"] - pg["strategies"][s]["reevaluation"]["fitness"]
             for (_, pg), (_, rc) in zip(runs["pg"], runs["pgrc"])]
        all_d.append(d)
        m, h = mean_ci95(d)
        ahead = lead([p for p, _ in runs["pg"]], [p for p, _ in runs["pgrc"]], s)
        inert_txt = ("–" if inert is None else
                     ", ".join(f"{n.split('.')[1]} {k}/{len(seeds)}" for n, k in inert_hits.items()) or "none")
        strong_txt = "–" if strong is None else f"{strong_hits[0]}/{strong_hits[1]}"
        n_in = sum(i <= 3 for i in its)
        kinds_txt = ", ".join(f"{k} {v / len(seeds):.1f}" for k, v in sorted(kinds.items())) or "none"
        print(f"| {s} | {statistics.median(its)}, {max(its)} ({n_in}/{len(its)}) | {inert_txt} | {strong_txt} | {kinds_txt} "
              f"| {m:+.3f} ± {h:.3f} | {wilcoxon(np.array(d)):.2g} | {ahead if ahead is not None else 'never'} |")
        out["strategies"][s] = {"unused_out": its, "inert": inert_hits, "strong": strong_hits, "kinds": kinds,
                                "d": d, "lead": ahead}
    mean_d = np.mean(np.array(all_d), axis=0)
    m, h = mean_ci95(mean_d)
    print(f"mean over strategies, PG-RC − PG: {m:+.4f} ± {h:.4f} (Wilcoxon p = {wilcoxon(mean_d):.2g}, {len(seeds)} seeds)")
    evals = {a: [r["evaluations"] for _, r in runs[a]] for a in runs}
    print(f"evaluations per run: PG {statistics.median(evals['pg'])}, PG-RC {statistics.median(evals['pgrc'])} (median); "
          f"PG-RC's probes per run {statistics.median([r.get('probes', 0) for _, r in runs['pgrc']])}")
    out["mean_d"] = list(map(float, mean_d))
    if args.shifted:
        out["shifted"] = shifted(args, seeds, runs["pgrc"])
    (args.runs / "relevance_learn.json").write_text(json.dumps(out, indent=1))


def shifted(args, seeds: list[int], sims: list[tuple[Path, dict]]) -> dict:
    res = {}
    for alg in ("pg", "pgrc"):
        res[alg] = []
        for seed, (sim, _) in zip(seeds, sims):
            ov = ["experiment=robot", "scenario=attack_left_shifted", "evaluator=process", f"evaluator.workers={args.workers}",
                  f"algorithm={alg}", f"seed={seed}", f"start.from={sim}:S4", f"budget.factor={args.shifted_factor}",
                  f"final.repeats={args.shifted_repeats}"]
            res[alg].append(run_once(f"shifted-{alg}-s{seed}", ov, args.runs, args.reuse)[1])
    F = {a: [r["strategies"]["S4"]["reevaluation"]["fitness"] for r in res[a]] for a in res}
    start = [r["strategies"]["S4"]["start_fitness"] for r in res["pg"]]
    print(f"\nThe shifted world (S4, layer 3, experiment=robot's protocol, {args.shifted_factor:g}·24 evaluations, "
          f"no common random numbers; from each PG-RC run's S4 result and frozen set; {args.shifted_repeats} fresh seeds)")
    d = [b - a for a, b in zip(F["pg"], F["pgrc"])]
    m, h = mean_ci95(d)
    print(f"PG-RC − PG: {m:+.4f} ± {h:.4f} (Wilcoxon p = {wilcoxon(np.array(d)):.2g}); "
          f"PG {np.mean(F['pg']):.4f}, PG-RC {np.mean(F['pgrc']):.4f}, the transferred start {np.mean(start):.4f}")
    summary = {"F": F, "start": start, "d": d}
    for alg in res:
        g = [r["strategies"]["S4"]["reevaluation"]["fitness"] - r["strategies"]["S4"]["start_fitness"] for r in res[alg]]
        m, h = mean_ci95(g)
        kept = [len(r["strategies"]["S4"]["layers"]["3"]["active"]) for r in res[alg]]
        evals = [r["evaluations"] for r in res[alg]]
        race = [r["race"]["evaluations"] for r in res[alg]]
        print(f"{alg:5s} gain over the transferred start {m:+.4f} ± {h:.4f} (evidence: {'yes' if m - h > 0 else 'no'}; "
              f"worse in {sum(x < 0 for x in g)}/{len(g)}); parameters kept {statistics.median(kept)} of 24; "
              f"evaluations {statistics.median(evals)} of which the race {statistics.median(race)} (median)")
        summary[alg] = {"gain": g, "kept": kept, "evaluations": evals, "race": race}
    return summary


if __name__ == "__main__":
    main()
