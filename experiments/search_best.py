"""The best point known per strategy, searched over the whole chain (``start.from=best_S1`` .. ``best``).

    python experiments/search_best.py --publish plugins/soccer/best_known.json --out experiments/results
    python experiments/search_best.py --smoke                       # tiny sizes, seconds, writes nothing tracked
    python experiments/search_best.py --from outputs/learn/run-0 outputs/learn/run-1   # also from learned points
    python experiments/search_best.py --starts best --from outputs/first_try/learn-pg-s* --from-top 1   # refine

For each strategy of ``--strategies``, one CMA-ES (pycma's own ask/tell, normalized coordinates
u = (θ − low)/Δ with bounds [0, 1]) over every parameter the strategy's chain reads, all three
layers at once (gait 11, control 4, kick 23 less those its kick never reads: the straight kick
keeps the pan at 0; the paper's 24th kick parameter is read by nothing and left out), from each
start of ``--starts`` (``default``: the first try ⁰X; ``tuned``: the tuned dive; ``best``: the
strategy's best point published before, ``start.from=best_Sk``) and from each learned run of
``--from`` (that run's result for the strategy, ``start.from=RUN_DIR:S``; with ``--from-top K``
only the K runs whose result for the strategy is best). F is the
chain's fitness, eq. 2 with unit weights, every term; an evaluation is the mean of ``--repeats``
experiments run by pgrc's own runner (``pgrc.evaluation.experiment`` through the process
evaluator), every point of a generation on the same seeds (common random numbers), each
generation on new ones. The searches of all strategies and starts advance one generation at a
time in one batch, so the workers stay busy.

Nothing hides a gain: every search keeps its ``--candidates`` best distinct points by their noisy
means, plus CMA-ES's final mean; then every candidate of every start, every learned result as it
stands, the first try, the tuned start, the reference kick (``start.from=reference``) and the best
point published before run on the same ``--fresh`` fresh seeds
(from ``--fresh-first``, far from any search's and any learning run's seeds), and the best mean
is the strategy's best point. Printed per strategy: F (mean ± 95 % interval over the fresh seeds),
f_WG / f_BC / f_BK and the head-strike share of each, the best point's gain over the first try
(paired on the seeds), and the start its search began from. The best is picked from many
candidates on these seeds: its F is optimistic by about the spread of the top candidates' means.

``--out DIR`` gets ``search_best.json`` (every candidate's figures); ``--publish FILE`` writes the
best points as the data file the soccer world ships (``plugins/soccer/best_known.json``), from
which ``groups_attack.named_starts()`` registers ``best_S1`` .. ``best_S5`` and ``best``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
from _common import Evaluate, command_line, compose, start_values, summarize  # noqa: E402

STUDY = Study(
    doc="The best point known per strategy: CMA-ES over the whole chain from several starts, re-evaluated on fresh seeds",
    smoke=["--smoke"], expect="best point known", seeds="--fresh", workers="--workers", out="--out",
)

SEARCH_FIRST = 20_000  # the searches' seeds: run r, generation g → SEARCH_FIRST + 1000·r + repeats·g + i
FRESH_FIRST = 90_000  # the fresh seeds that compare every candidate (never a search's or a learning run's)
GROUPS = ("gait", "control", "kick")
KNOWN = "known before"  # the candidate that is the strategy's best point published before this search
SMOKE = ["--strategies", "S4", "--starts", "default", "--evaluations", "2", "--popsize", "2", "--candidates", "1",
         "--fresh", "2", "--workers", "1"]


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--strategies", default="S1,S2,S3,S4,S5")
    ap.add_argument("--starts", default="default,tuned",
                    help="named starts each strategy's searches begin from ('best': the strategy's own best_Sk, "
                         "the point known before this search)")
    ap.add_argument("--from", dest="runs", nargs="*", type=Path, default=[],
                    help="learned runs: each one's result per strategy is one more start")
    ap.add_argument("--from-top", type=int, default=None,
                    help="of the --from runs, per strategy only the K whose result for it is best (its final fitness)")
    ap.add_argument("--evaluations", type=int, default=300, help="evaluations per search")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="minutes of wall time after which the searches stop, whatever is left of --evaluations")
    ap.add_argument("--repeats", type=int, default=2, help="experiments per evaluation (common seeds per generation)")
    ap.add_argument("--sigma0", type=float, default=0.15, help="CMA-ES's initial step, normalized units")
    ap.add_argument("--popsize", type=int, default=None, help="CMA-ES's population (default pycma's 4 + 3 ln n)")
    ap.add_argument("--candidates", type=int, default=4, help="best distinct points kept per search, besides its mean")
    ap.add_argument("--fresh", type=int, default=100, help="fresh seeds comparing the candidates")
    ap.add_argument("--fresh-first", type=int, default=FRESH_FIRST)
    ap.add_argument("--seed", type=int, default=0, help="CMA-ES's seeds")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("outputs/search_best"), help="directory of search_best.json")
    ap.add_argument("--publish", type=Path, default=None, help="write the best points as this data file")
    ap.add_argument("--smoke", action="store_true", help="tiny sizes: " + " ".join(SMOKE))
    args = ap.parse_args(argv)
    if args.smoke:
        args = ap.parse_args([*(sys.argv[1:] if argv is None else argv), *SMOKE])
    if args.from_top is not None and args.from_top < 1:
        ap.error("--from-top must be at least 1")
    for name, low in (("evaluations", 1), ("repeats", 1), ("candidates", 1), ("fresh", 2), ("workers", 1)):
        if getattr(args, name) < low:
            ap.error(f"--{name} must be at least {low}")
    if not 0 < args.sigma0 <= 1:
        ap.error("--sigma0 must be in (0, 1] (normalized units)")
    if args.popsize is not None and args.popsize < 2:
        ap.error("--popsize must be at least 2")
    return args


# -- the chain's parameters ------------------------------------------------------------------------


class Chain:
    """A strategy's chain, the raw first try ⁰X and the normalized coordinates of what the chain reads."""

    def __init__(self, strategy: str, behaviors, x0: dict[str, float], read: list[str]) -> None:
        from pgrc.params import ParameterSpace
        from pgrc.plugins import load_registry

        registry = load_registry()
        groups = [registry.group(g, "soccer") for g in GROUPS]
        full = ParameterSpace.from_groups(groups)
        self.strategy, self.behaviors, self.x0 = strategy, tuple(behaviors), dict(x0)
        self.group_names = list(full.names)  # every parameter of the world's groups (no added θ_BK,24)
        self.names = [n for n in full.names if n in read]
        idx = [full.index(n) for n in self.names]
        self.low, self.high = full.low[idx], full.high[idx]

    def unit(self, raw: dict[str, float]) -> np.ndarray:
        return (np.array([raw[n] for n in self.names]) - self.low) / (self.high - self.low)

    def point(self, u: np.ndarray) -> dict[str, float]:
        """The raw job parameters of u: ⁰X with the chain's searched parameters replaced."""
        raw = self.low + np.clip(u, 0.0, 1.0) * (self.high - self.low)
        return {**self.x0, **{n: float(v) for n, v in zip(self.names, raw)}}


def top_runs(runs: list[Path], strategy: str, k: int | None) -> list[Path]:
    """The learned runs whose result for ``strategy`` is among the ``k`` best (their final fitness); all with k None."""
    if k is None:
        return list(runs)
    fit = {}
    for run in runs:
        res = json.loads((run / "results.json").read_text(encoding="utf-8"))
        f = ((res.get("strategies") or {}).get(strategy) or {}).get("fitness")
        if f is not None:
            fit[run] = f
    return sorted(fit, key=lambda r: -fit[r])[:k]


def chain_reads(ev: Evaluate, behaviors, x0: dict[str, float], seeds) -> list[str]:
    """The parameters of ``GROUPS`` that the chain read in any of the experiments on ``seeds`` at ⁰X."""
    from pgrc.evaluation.experiment import Job

    outs = run_jobs(ev, [Job(tuple(behaviors), dict(x0), {"approach": 1.0, "control": 1.0, "kick": 1.0}, s)
                      for s in seeds])
    unread = set.intersection(*(set(o.unread or ()) for o in outs))
    return [n for n in x0 if n.split(".")[0] in GROUPS and n not in unread]


# -- the searches ----------------------------------------------------------------------------------


class Search:
    """One CMA-ES from one start on one strategy, with its best distinct noisy points."""

    def __init__(self, r: int, chain: Chain, start: str, u0: np.ndarray, args: argparse.Namespace) -> None:
        import cma

        self.r, self.chain, self.start, self.u0 = r, chain, start, np.clip(u0, 0.0, 1.0)
        opts = {"bounds": [0.0, 1.0], "seed": args.seed + 1 + r, "verbose": -9, "maxfevals": args.evaluations}
        if args.popsize:
            opts["popsize"] = args.popsize
        self.es = cma.CMAEvolutionStrategy(self.u0.tolist(), args.sigma0, opts)
        self.budget, self.used, self.generation = args.evaluations, 0, 0
        self.seen: list[tuple[float, np.ndarray]] = []  # (noisy mean, u) of every point evaluated
        self.asked: list[np.ndarray] = []

    def done(self) -> bool:
        return self.used >= self.budget or bool(self.es.stop())

    def seeds(self, repeats: int) -> list[int]:
        return [SEARCH_FIRST + 1000 * self.r + repeats * self.generation + i for i in range(repeats)]

    def ask(self) -> list[np.ndarray]:
        n = min(self.es.popsize, self.budget - self.used)
        self.asked = [np.asarray(x) for x in self.es.ask()]
        return self.asked[:n]

    def tell(self, means: list[float]) -> None:
        """CMA-ES minimizes: it is told −F. A last, partial generation is kept but not told."""
        self.seen += [(m, u) for m, u in zip(means, self.asked)]
        if len(means) == len(self.asked):
            self.es.tell(self.asked, [-m for m in means])
        self.used += len(means)
        self.generation += 1

    def candidates(self, k: int) -> list[tuple[str, np.ndarray]]:
        """The ``k`` best distinct evaluated points by noisy mean (at least 0.02 apart in u, RMS) and the mean."""
        out: list[tuple[str, np.ndarray]] = []
        for m, u in sorted(self.seen, key=lambda t: -t[0]):
            if len(out) == k:
                break
            if all(np.sqrt(np.mean((u - v) ** 2)) > 0.02 for _, v in out):
                out.append((f"{self.start} point {len(out) + 1} (noisy {m:.3f})", u))
        return out + [(f"{self.start} CMA-ES mean", np.asarray(self.es.mean))]


def search(searches: list[Search], ev: Evaluate, repeats: int, minutes: float | None) -> None:
    """Every search one generation at a time, all generations of a round in one batch; no new round
    after ``minutes`` of wall time."""
    t0 = time.perf_counter()
    rounds = 0
    while True:
        live = [s for s in searches if not s.done()]
        if not live:
            break
        if minutes is not None and time.perf_counter() - t0 > 60 * minutes:
            print(f"  --time-limit {minutes} min reached after {rounds} rounds", flush=True)
            break
        batch, jobs = [], []
        for s in live:
            seeds = s.seeds(repeats)
            pts = s.ask()
            batch.append((s, len(pts)))
            jobs += [(s.chain.behaviors, s.chain.point(u), seeds) for u in pts]
        flat = [(b, p, seed) for b, p, seeds in jobs for seed in seeds]
        records = run_jobs(ev, [_job(b, p, seed) for b, p, seed in flat])
        fit = [o.fitness for o in records]
        k = 0
        for s, n in batch:
            means = [float(np.mean(fit[k + i * repeats:k + (i + 1) * repeats])) for i in range(n)]
            k += n * repeats
            s.tell(means)
        rounds += 1
        if rounds % 5 == 0 or not any(not s.done() for s in searches):
            best = {f"{s.chain.strategy}/{s.start}": max(m for m, _ in s.seen) for s in searches}
            print(f"  [{time.perf_counter() - t0:5.0f} s] round {rounds}: evaluations "
                  f"{sum(s.used for s in searches)}; best noisy " + ", ".join(f"{k} {v:.2f}" for k, v in best.items()),
                  flush=True)


EXPERIMENTS_RUN = [0]


def run_jobs(ev: Evaluate, jobs: list) -> list:
    """The evaluator's outcomes of ``jobs``, counted."""
    EXPERIMENTS_RUN[0] += len(jobs)
    return ev.ev.run(jobs)


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and of its reaped children (the closed evaluator's workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _job(behaviors, params, seed):
    from pgrc.evaluation.experiment import Job

    return Job(tuple(behaviors), dict(params), {"approach": 1.0, "control": 1.0, "kick": 1.0}, int(seed))


# -- the fresh re-evaluation -----------------------------------------------------------------------


def figures(records: list[dict]) -> dict:
    from pgrc.stats import half_ci95

    out = summarize(records)
    out["ci95"] = half_ci95([r["fitness"] for r in records])
    out["fitness"] = [r["fitness"] for r in records]
    return out


def main(argv: list[str] | None = None) -> None:
    from pgrc.stats import half_ci95

    args = parse(argv)
    t_start, cpu_start = time.perf_counter(), cpu_seconds()
    base = compose(["experiment=learn"])
    names = [s.strip() for s in args.strategies.split(",") if s.strip()]
    unknown = [s for s in names if s not in base.strategies]
    if unknown or not names:
        sys.exit(f"search_best: --strategies {args.strategies!r}: unknown {unknown}; known: {', '.join(base.strategies)}")
    starts = [s.strip() for s in args.starts.split(",") if s.strip()]
    named = {"default": start_values(compose(["experiment=learn"]), "default")}
    for s in {*starts, "tuned", "reference"} - {"default", "best"}:
        try:
            named[s] = start_values(compose(["experiment=learn"]), s)
        except Exception as exc:  # a start the world does not name: one line
            sys.exit(f"search_best: --starts: {s!r}: {exc}")
    known = {}  # the best points known so far (plugins/soccer/best_known.json), where the world ships them
    for s in names:
        try:
            known[s] = start_values(compose(["experiment=learn"]), f"best_{s}")
        except Exception as exc:
            if "best" in starts:
                sys.exit(f"search_best: --starts best: no best point known for {s} ({exc})")
    for run in args.runs:
        if not (run / "results.json").is_file():
            sys.exit(f"search_best: --from {run}: no results.json there (give a finished pgrc run's directory)")
    x0 = named["default"]
    fresh = [args.fresh_first + i for i in range(args.fresh)]
    ev = Evaluate("attack_left", {}, args.workers)
    try:
        chains: dict[str, Chain] = {}
        searches: list[Search] = []
        for s in names:
            chains[s] = Chain(s, base.strategies[s], x0, chain_reads(ev, base.strategies[s], x0, [SEARCH_FIRST - 1, SEARCH_FIRST - 2]))
            sources = [(st, known[s] if st == "best" else named[st]) for st in starts]
            for run in top_runs(args.runs, s, args.from_top):
                try:
                    sources.append((f"{run.name}", start_values(compose(["experiment=learn"]), f"{run}:{s}")))
                except Exception as exc:
                    print(f"  --from {run}: no start for {s} ({exc}); skipped", flush=True)
            for label, raw in sources:
                searches.append(Search(len(searches), chains[s], label, chains[s].unit({**x0, **raw}), args))
        if args.fresh_first < SEARCH_FIRST + 1000 * len(searches) or args.repeats * args.evaluations > 1000:
            sys.exit(f"search_best: --fresh-first {args.fresh_first} must be at least {SEARCH_FIRST + 1000 * len(searches)} "
                     "and --repeats × --evaluations at most 1000 (every search's seeds below the fresh ones, none shared)")
        print(f"{len(searches)} searches ({', '.join(names)} × {', '.join(dict.fromkeys(se.start for se in searches))}), "
              f"{args.evaluations} evaluations of {args.repeats} experiments each, σ0 {args.sigma0}; "
              f"parameters searched: " + ", ".join(f"{s} {len(c.names)}" for s, c in chains.items()), flush=True)
        search(searches, ev, args.repeats, args.time_limit)
        search_wall = time.perf_counter() - t_start

        results = {}
        for s in names:
            c = chains[s]
            points = {"default": x0, "tuned": {**x0, **named["tuned"]}, "reference": {**x0, **named["reference"]}}
            origin = {"default": "default", "tuned": "tuned", "reference": "reference"}
            if s in known:  # the point known before: a new best must beat it on these seeds
                points[KNOWN], origin[KNOWN] = {**x0, **known[s]}, KNOWN
            for se in (se for se in searches if se.chain is c):
                if se.start not in named and se.start != "best":  # a learned run's result: a candidate as it stands
                    points[se.start], origin[se.start] = c.point(se.u0), se.start
                for label, u in se.candidates(args.candidates):
                    points[label] = c.point(u)
                    origin[label] = se.start
            labels = list(points)
            outs = run_jobs(ev, [_job(c.behaviors, points[lab], seed) for lab in labels for seed in fresh])
            recs = [o.record() for o in outs]
            rows = {lab: figures(recs[i * len(fresh):(i + 1) * len(fresh)]) for i, lab in enumerate(labels)}
            best = max(labels, key=lambda lab: rows[lab]["F"])
            d = np.array(rows[best]["fitness"]) - np.array(rows["default"]["fitness"])
            results[s] = {"points": points, "rows": rows, "best": best, "from": origin[best],
                          "gain": float(d.mean()), "gain_ci95": half_ci95(d), "searched": c.names}
            print(f"  [{time.perf_counter() - t_start:5.0f} s] {s}: {len(labels)} points on {len(fresh)} fresh seeds",
                  flush=True)
    finally:
        ev.close()

    wall, cpu = time.perf_counter() - t_start, cpu_seconds() - cpu_start
    experiments_run = EXPERIMENTS_RUN[0]
    print(f"\nthe best point known per strategy: F on {len(fresh)} common fresh seeds ({fresh[0]}…{fresh[-1]}), "
          "mean ± 95 % interval; whole chain, eq. 2 unit weights")
    for s, res in results.items():
        rows = res["rows"]
        print(f"\n{s} ({' → '.join(chains[s].behaviors)}; {len(res['searched'])} parameters searched)")
        print(f"  {'point':34} {'F':>15} {'f_WG':>6} {'f_BC':>6} {'f_BK':>6} {'head':>5}")
        for name, lab in (("first try (default)", "default"), ("tuned", "tuned"), ("reference", "reference"),
                          *((("best known before", KNOWN),) if KNOWN in rows else ()), (f"best: {res['best']}", res["best"])):
            r = rows[lab]
            print(f"  {name:34} {r['F']:7.3f} ± {r['ci95']:.3f} {r['f_WG']:6.3f} {r['f_BC']:6.3f} {r['f_BK']:6.3f} "
                  f"{r['head']:5.0%}")
        pct = 100 * res["gain"] / rows["default"]["F"] if rows["default"]["F"] else math.nan
        print(f"  best over the first try: {res['gain']:+.3f} ± {res['gain_ci95']:.3f} ({pct:+.1f} %), "
              f"from start '{res['from']}'")
        others = sorted((lab for lab in rows if lab not in ("default", "tuned", "reference")), key=lambda lab: -rows[lab]["F"])
        if res["best"] == KNOWN:
            print("  the best point known before stays the best")
        elif KNOWN in rows:
            d = np.array(rows[res["best"]]["fitness"]) - np.array(rows[KNOWN]["fitness"])
            print(f"  over the best point known before (F {rows[KNOWN]['F']:.3f}): {d.mean():+.3f} ± {half_ci95(d):.3f}")
        print("  candidates: " + "; ".join(f"{lab} {rows[lab]['F']:.3f}" for lab in others[:6]))
    overall = max(results, key=lambda s: results[s]["rows"][results[s]["best"]]["F"])
    print(f"\nbest strategy: {overall} ({results[overall]['rows'][results[overall]['best']]['F']:.3f}); "
          f"{experiments_run} experiments; wall {wall:.0f} s (the searches {search_wall:.0f} s), CPU {cpu:.0f} s "
          f"(this process and its workers; load average {os.getloadavg()[0]:.1f} at the end)")

    command = command_line("search_best.py", argv)
    budget = {"searches_per_strategy": len(searches) // len(names), "evaluations": args.evaluations,
              "evaluations_used": {f"{se.chain.strategy}/{se.start}": se.used for se in searches},
              "time_limit_min": args.time_limit, "experiments": experiments_run,
              "repeats": args.repeats, "sigma0": args.sigma0, "popsize": args.popsize or "pycma default",
              "candidates": args.candidates, "fresh": args.fresh}
    date = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    args.out.mkdir(parents=True, exist_ok=True)
    full = {"command": command, "date": date, "budget": budget, "fresh_seeds": fresh, "wall_s": wall, "best": overall,
            "strategies": {s: {"best": r["best"], "from": r["from"], "gain": r["gain"], "gain_ci95": r["gain_ci95"],
                               "searched": r["searched"],
                               "rows": {lab: {k: v for k, v in row.items() if k != "fitness"} for lab, row in r["rows"].items()}}
                           for s, r in results.items()}}
    (args.out / "search_best.json").write_text(json.dumps(full, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out / 'search_best.json'}")
    if args.publish is not None:
        data = {"about": "the best point known per strategy in the soccer world (experiments/search_best.py): "
                         "raw values of every parameter of its chain (gait, control, kick); F on the fresh seeds",
                "command": command, "date": date, "budget": budget, "fresh_seeds": fresh, "best": overall,
                "strategies": {}}
        for s, r in results.items():
            row = r["rows"][r["best"]]
            data["strategies"][s] = {
                "params": {n: r["points"][r["best"]][n] for n in chains[s].group_names},
                "F": row["F"], "ci95": row["ci95"], "f_WG": row["f_WG"], "f_BC": row["f_BC"], "f_BK": row["f_BK"],
                "from": r["from"], "first_try_F": r["rows"]["default"]["F"], "gain": r["gain"], "gain_ci95": r["gain_ci95"]}
        args.publish.parent.mkdir(parents=True, exist_ok=True)
        args.publish.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        print(f"wrote {args.publish}")


if __name__ == "__main__":
    main()
