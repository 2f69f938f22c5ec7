"""pycma, Nevergrad and Optuna run directly and through pgrc, and every optimizer pgrc ships, on the
24-D noisy landscapes of ``landscapes.py``: the parity of each library with itself, and the comparison.

    python experiments/optimizers.py --seeds 10 --data outputs/optimizers      # every arm (long: TPE)
    python experiments/optimizers.py --seeds 10 --data outputs/optimizers --arms tpe-direct tpe-rec
    python experiments/optimizers.py --seeds 10 --data outputs/optimizers --out docs/reports   # the report
    python experiments/optimizers.py --seeds 10 --workers 2 --data outputs/optimizers   # 2 runs at once
    python experiments/optimizers.py --soccer --seeds 2 --workers 2 --data outputs/optimizers_soccer  # hours
    python experiments/optimizers.py --no-run --data experiments/results/optimizers.jsonl --soccer-data \
        experiments/results/optimizers_soccer.jsonl --out docs/reports   # docs/reports/optimizers.md again
    python experiments/optimizers.py --smoke                                    # seconds: 1 seed, 2 arms

Protocol, the same for every arm: a landscape of ``landscapes.py`` (start 0.5 in every coordinate,
optimum 1), 240 evaluations (10·k, k = 24), each the mean of 2 noisy experiments, run seeds
0..N−1. The result of an arm is the point it returns, scored noise-free (``Landscape.true``).

Direct arms (``*-direct``) run the library alone, as its user would, with its own ask/tell and the
landscape's noise (``Landscape.evaluate``), for 240 evaluations, and return the library's own
recommendation: pycma (σ0 0.1, bounds [0, 1]) its mean; Nevergrad (an ``ng.p.Array`` in [0, 1],
noisy, budget 240, one worker) ``recommend()``; Optuna (``suggest_float`` in [0, 1], seeded sampler)
its best trial. pgrc arms run ``pgrc.api.run`` on the same landscape as a world
(``_landscape_world.py``: one behavior, one group of 24 parameters, one term): the start is
evaluated first and counted, and the session returns what ``selection.rule`` says —
``*-rec``: ``selection.rule=recommendation`` (the library's own pick, no evaluation spent on it;
pgrc's ``cmaes`` with ``evaluate_mean=false``, so its ask/tell is pycma's alone); ``*-race``:
pgrc's defaults (the race at the session's end keeps up to 25 % of the budget, and returns a
challenger only if it beats the start on fresh seeds), without (``-race``) and with
(``-race-crn``) common random numbers. Common random numbers make the points of one iteration
share seeds; a batch of one point (Nevergrad and Optuna at ``batch=1``) shares with nothing, so
their ``-race-crn`` arms run at ``algorithm.batch=2`` (``CRN_BATCH``). ``*-direct-bounded`` arms run
the library directly on pgrc's scoring of an experiment: a fitness term scores in [0, 1], and an
experiment outside it is a failed one that scores ``failure_penalty`` (0).

The soccer world (``--soccer``): ``pgrc experiment=learn start.from=default`` with each optimizer
(``SOCCER``: the libraries at ``algorithm.batch=2``), run seeds 0..N−1, ``evaluator=process`` with
``--workers`` workers, one run at a time; the same budget and, at a run seed, the same final fresh
seeds for every optimizer; each strategy's result and its start on those seeds.

Columns: the noise-free final value (mean and 95 % interval over seeds); the evaluations until the
first evaluated point within 90 % of the optimum (noise-free; median over the seeds that got
there, and how many did); results worse than the start (noise-free); the race's evaluations; the
wall time per run (this machine, shared: an upper bound). Parity: per library and landscape, the
pgrc arm against the direct one paired by seed (Wilcoxon signed-rank p, mean difference); they
agree when p > 0.05 or |mean difference| < 0.01 of the optimum.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from pgrc.commands.bench import Study, shared
from pgrc.stats import mean_ci95, wilcoxon

shared(__file__, "_common", "landscapes")  # experiments/_common.py and landscapes.py, importable by name
from _common import command_line, default_out  # noqa: E402
from landscapes import NOISE, landscapes  # noqa: E402

STUDY = Study(
    doc="pycma, Nevergrad and Optuna directly and through pgrc, and every optimizer, on the 24-D landscapes",
    smoke=["--smoke"], expect="parity", seeds="--seeds", out="--out",
)

BUDGET, EXPERIMENTS, K = 240, 2, 24
LANDSCAPES = ["sep0-near", "sep50-far", "rot0-near", "chain25-near", "heavy50-near"]
SIGMA0 = 0.1  # pycma's σ0, directly and through pgrc (pgrc's cmaes default)
TARGET = 0.9  # of the optimum (1)
BEGIN, END = "<!-- reading: begin -->", "<!-- reading: end -->"  # the report's hand-written part

# the libraries' direct runs: arm -> (library, what)
DIRECT = {"pycma-direct": ("pycma", None), "ngopt-direct": ("nevergrad", "NGOpt"),
          "tbpsa-direct": ("nevergrad", "TBPSA"), "optuna-cmaes-direct": ("optuna", "cmaes"),
          "tpe-direct": ("optuna", "tpe")}
# the optimizers through pgrc: name -> algorithm section
ALGORITHMS = {
    "pg": {"name": "pg"}, "pgrc": {"name": "pgrc"}, "cmaes": {"name": "cmaes"}, "random": {"name": "random"},
    "ngopt": {"name": "nevergrad", "optimizer": "NGOpt"}, "tbpsa": {"name": "nevergrad", "optimizer": "TBPSA"},
    "optuna-cmaes": {"name": "optuna", "sampler": "cmaes"}, "tpe": {"name": "optuna", "sampler": "tpe"},
}
BATCH_ONE = {"ngopt", "tbpsa", "optuna-cmaes", "tpe"}  # one point per iteration: common random numbers share nothing
CRN_BATCH = 2  # their rows with common random numbers: `algorithm.batch=2`, the two points of a round share seeds
# the parity pairs: library -> (direct arm, pgrc's own pick, pgrc's defaults)
PARITY = {"pycma (CMA-ES)": ("pycma-direct", "cmaes-rec", "cmaes-race"),
          "Nevergrad NGOpt": ("ngopt-direct", "ngopt-rec", "ngopt-race"),
          "Nevergrad TBPSA": ("tbpsa-direct", "tbpsa-rec", "tbpsa-race"),
          "Optuna CMA-ES": ("optuna-cmaes-direct", "optuna-cmaes-rec", "optuna-cmaes-race"),
          "Optuna TPE": ("tpe-direct", "tpe-rec", "tpe-race")}
COMPARISON = ["pg", "pgrc", "cmaes", "ngopt", "tbpsa", "optuna-cmaes", "tpe", "random"]
LABEL = {"pg": "PG", "pgrc": "PG-RC", "cmaes": "CMA-ES (pycma)", "ngopt": "Nevergrad NGOpt",
         "tbpsa": "Nevergrad TBPSA", "optuna-cmaes": "Optuna CMA-ES", "tpe": "Optuna TPE", "random": "random search"}


def arms() -> list[str]:
    out = list(DIRECT) + [f"{a}-bounded" for a in DIRECT]  # -bounded: scored as pgrc scores an experiment
    out += [f"{a}-rec" for a in ("cmaes", "ngopt", "tbpsa", "optuna-cmaes", "tpe")]
    out += [f"{a}-race" for a in ALGORITHMS]
    out += [f"{a}-race-crn" for a in ALGORITHMS]  # the one-point-per-iteration ones at batch=CRN_BATCH
    return out


# -- the direct runs -----------------------------------------------------------------------------


def first_hit(values: list[float]) -> int | None:
    """1-based index of the first evaluation whose noise-free value reaches the target."""
    return next((i + 1 for i, v in enumerate(values) if v >= TARGET), None)


def bounded(L, z: np.ndarray, noise: np.random.Generator) -> float:
    """One evaluation as pgrc scores it: its experiments drawn as ``Landscape.evaluate`` draws them,
    but one outside [0, 1] is a failed experiment scoring ``failure_penalty`` (0): a fitness term
    scores in [0, 1] (pgrc.evaluation.experiment)."""
    f = float(L.true(z)[0])
    dist, scale = NOISE[L.noise]
    n = noise.standard_t(2, size=(1, EXPERIMENTS)) if dist == "t2" else noise.standard_normal((1, EXPERIMENTS))
    v = f + scale * n[0]
    return float(np.where((v >= 0.0) & (v <= 1.0), v, 0.0).mean())


def direct(arm: str, L, seed: int) -> dict:
    lib, what = DIRECT[arm.removesuffix("-bounded")]
    noise = np.random.default_rng([31, seed])  # the landscape's noise of this run
    true: list[float] = []

    def evaluate(z: np.ndarray) -> float:
        true.append(float(L.true(z)[0]))
        if arm.endswith("-bounded"):
            return bounded(L, z, noise)
        return float(L.evaluate(z[None, :], noise, EXPERIMENTS)[0])

    if lib == "pycma":
        import cma

        es = cma.CMAEvolutionStrategy(list(L.x0), SIGMA0, {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9,
                                                           "verb_log": 0, "verb_disp": 0})
        while len(true) + es.popsize <= BUDGET and not es.stop():
            zs = es.ask()
            es.tell(zs, [-evaluate(np.clip(z, 0, 1)) for z in zs])
        x = np.clip(es.mean, 0, 1)
    elif lib == "nevergrad":
        import nevergrad as ng

        p = ng.p.Array(init=L.x0.copy(), lower=0.0, upper=1.0)
        p.function.deterministic = False
        p.random_state = np.random.RandomState(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            opt = ng.optimizers.registry[what](parametrization=p, budget=BUDGET, num_workers=1)
            for _ in range(BUDGET):
                c = opt.ask()
                opt.tell(c, -evaluate(np.asarray(c.value, float)))
            x = np.asarray(opt.recommend().value, float)
    else:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        names = [f"u{j}" for j in range(K)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sampler = (optuna.samplers.CmaEsSampler(x0=dict(zip(names, map(float, L.x0))), seed=seed,
                                                    warn_independent_sampling=False)
                       if what == "cmaes" else optuna.samplers.TPESampler(seed=seed, warn_independent_sampling=False))
            study = optuna.create_study(direction="maximize", sampler=sampler)
            for _ in range(BUDGET):
                t = study.ask()
                z = np.array([t.suggest_float(n, 0.0, 1.0) for n in names])
                study.tell(t, evaluate(z))
        x = np.array([study.best_params[n] for n in names])
    return {"value": float(L.true(x)[0]), "evaluations": len(true), "to_target": first_hit(true), "race": 0}


# -- the runs through pgrc -------------------------------------------------------------------------


def through_pgrc(arm: str, L, seed: int, root: Path) -> dict:
    from pgrc.api import run
    from pgrc.config import FinalConfig, RunConfig, ScenarioConfig, SelectionConfig
    from pgrc.runs.journal import read_jsonl

    name, _, rule = arm.partition("-r")  # "<algorithm>-rec" | "<algorithm>-race[-crn]"
    rule = "r" + rule
    alg = dict(ALGORITHMS[name])
    if rule == "rec" and name == "cmaes":
        alg["evaluate_mean"] = False  # its ask/tell is then pycma's alone
    if rule.endswith("crn") and name in BATCH_ONE:
        alg["batch"] = CRN_BATCH  # a batch of one shares its seeds with nothing
    cfg = RunConfig(algorithm=alg, scenario=ScenarioConfig("landscape", {"landscape": L.name}),
                    strategies={"L": ["landscape_point"]}, plugins=["_landscape_world"], seed=seed,
                    repeats=EXPERIMENTS, final=FinalConfig(repeats=0, start=False), progress=False, sinks=["journal"],
                    common_random_numbers=rule.endswith("crn"),
                    selection=SelectionConfig(rule="recommendation" if rule == "rec" else "race"))
    d = Path(tempfile.mkdtemp(dir=root)) / "run"
    res = run(cfg, d)
    if res.get("status") != "ok":
        raise SystemExit(f"{arm} {L.name} seed {seed}: pgrc run {res.get('status')}: {res.get('error')}")
    names = [f"x{j:02d}" for j in range(K)]
    x = np.array([res["strategies"]["L"]["params"][f"x.{n}"] for n in names])
    evals = read_jsonl(d / "evaluations.jsonl")
    true = [float(L.true(np.array([e["params"][f"x.{n}"] for n in names]))[0]) for e in evals if e["role"] != "race"]
    return {"value": float(L.true(x)[0]), "evaluations": len(evals), "to_target": first_hit(true),
            "race": sum(e["role"] == "race" for e in evals)}


def source_commit() -> str:
    """The commit of the code that runs: ``PGRC_COMMIT`` (a run from an exported snapshot), else the checkout's HEAD."""
    return os.environ.get("PGRC_COMMIT") or subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent).stdout.strip()


def records(data: Path) -> list[dict]:
    """The runs recorded in ``data``: a directory of records (``records/*.json``) or a ``.jsonl`` file of them."""
    if data.suffix == ".jsonl":
        return [json.loads(line) for line in data.read_text(encoding="utf-8").splitlines() if line.strip()]
    return [json.loads(p.read_text()) for p in sorted((data / "records").glob("*.json"))]


def run_arm(arm: str, L, seed: int, data: Path, root: Path) -> dict:
    if isinstance(L, str):  # a worker of --workers builds its own landscape
        L = landscapes([L])[L]
    path = data / "records" / f"{arm}__{L.name}__{seed}.json"
    if path.is_file():
        return json.loads(path.read_text())
    t0, load0 = time.perf_counter(), os.getloadavg()[0]
    rec = direct(arm, L, seed) if arm.removesuffix("-bounded") in DIRECT else through_pgrc(arm, L, seed, root)
    rec.update(arm=arm, landscape=L.name, seed=seed, start=float(L.true(L.x0)[0]), wall_s=time.perf_counter() - t0,
               load=[load0, os.getloadavg()[0]], commit=source_commit())  # the 1-min load at its start and end
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(rec))
    os.replace(tmp, path)
    print(f"[{time.strftime('%H:%M:%S')}] {arm:22s} {L.name:13s} seed {seed}: {rec['value']:.3f} "
          f"({rec['wall_s']:.1f} s)", flush=True)
    return rec


# -- the soccer world -----------------------------------------------------------------------------

# the optimizers on the soccer world: name -> pgrc overrides (the libraries at batch=CRN_BATCH: at
# experiment=learn the points of a round share their seeds, and the evaluator's 2 workers have 2 to run)
SOCCER = {
    "pg": ["algorithm=pg"], "pgrc": ["algorithm=pgrc"], "cmaes": ["algorithm=cmaes"],
    "ngopt": ["algorithm=nevergrad", "algorithm.optimizer=NGOpt", f"algorithm.batch={CRN_BATCH}"],
    "tbpsa": ["algorithm=nevergrad", "algorithm.optimizer=TBPSA", f"algorithm.batch={CRN_BATCH}"],
    "optuna-cmaes": ["algorithm=optuna", "algorithm.sampler=cmaes", f"algorithm.batch={CRN_BATCH}"],
    "tpe": ["algorithm=optuna", "algorithm.sampler=tpe", f"algorithm.batch={CRN_BATCH}"],
    "random": ["algorithm=random"],
}


def soccer_overrides(name: str, seed: int, workers: int) -> list[str]:
    """``pgrc experiment=learn`` from the first try with one optimizer: the same budget and, for a
    run seed, the same final fresh seeds for every optimizer."""
    return ["experiment=learn", "start.from=default", *SOCCER[name], f"seed={seed}", "evaluator=process",
            f"evaluator.workers={workers}"]


def soccer_run(name: str, seed: int, data: Path, workers: int) -> dict:
    """One soccer run's record (kept in ``data/records``, found again): per strategy its result's
    and its start's experiments on the run's final fresh seeds."""
    from _common import run_once

    path = data / "records" / f"{name}__{seed}.json"
    if path.is_file():
        return json.loads(path.read_text())
    load0, t0 = os.getloadavg()[0], time.perf_counter()
    _, res = run_once(f"{name}-s{seed}", soccer_overrides(name, seed, workers), data / "runs", reuse=True)
    if res.get("status") != "ok":
        raise SystemExit(f"soccer {name} seed {seed}: pgrc run {res.get('status')}: {res.get('error')}")
    strategies = {}
    for s, e in res["strategies"].items():
        strategies[s] = {"F": e["fitness"], "start": e["start_fitness"], "gain": e["gain"],
                         "worse": bool(e["worse_than_start"]), "evaluations": e["evaluations"],
                         "final": [x["fitness"] for x in e["reevaluation"]["experiments"]],
                         "final_start": [x["fitness"] for x in e["start"]["experiments"]]}
    rec = {"world": "soccer", "arm": name, "seed": seed, "overrides": soccer_overrides(name, seed, workers),
           "evaluations": res["evaluations"], "strategies": strategies, "wall_s": time.perf_counter() - t0,
           "load": [load0, os.getloadavg()[0]], "commit": source_commit()}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(rec))
    os.replace(tmp, path)
    print(f"[{time.strftime('%H:%M:%S')}] soccer {name:13s} seed {seed}: mean gain "
          f"{statistics.mean(v['F'] / v['start'] - 1 for v in strategies.values()):+.1%} ({rec['wall_s']:.0f} s, load "
          f"{load0:.1f}-{rec['load'][1]:.1f})", flush=True)
    return rec


def soccer_report(recs: list[dict]) -> list[str]:
    """The soccer world's rows: per optimizer and strategy the result's fitness on the final fresh
    seeds (mean [95 % interval] over the pooled experiments of its run seeds), its gain over the
    start on the same seeds, the results worse than their start, evaluations and wall time."""
    if not recs:
        return []
    names = [a for a in COMPARISON if any(r["arm"] == a for r in recs)]
    strategies = sorted({s for r in recs for s in r["strategies"]})
    seeds = sorted({r["seed"] for r in recs})
    gain = lambda r, s: r["strategies"][s]["F"] / r["strategies"][s]["start"] - 1.0  # noqa: E731
    out = ["## The soccer world: `pgrc experiment=learn start.from=default`", "",
           f"Every optimizer from the first try at the learn protocol's budget (10·k evaluations per session and "
           f"layer, 2 experiments each, common random numbers), its results re-evaluated on the run's final fresh "
           f"seeds ({len(recs[0]['strategies'][strategies[0]]['final'])} a strategy; the same seeds for every "
           f"optimizer at a run seed, and its start on the same seeds). Run seeds: "
           f"{', '.join(map(str, seeds))}. Nevergrad and Optuna at `algorithm.batch={CRN_BATCH}`. F: the eq.-2 "
           "fitness, mean [95 % interval] over the pooled fresh-seed experiments of the row's run seeds (rows of different "
           "runs are on different seeds: compare their gains); gain: F / F(start) − 1 "
           "on the same seeds, mean [95 % interval] over the (strategy, run seed) pairs; worse: pairs whose result is below its start; "
           "wall: s per run, 2 workers, with the load (1-min average) at its start and end (an upper bound).", "",
           "| optimizer | runs | " + " | ".join(f"{s} F" for s in strategies)
           + " | mean gain | worse than start | evaluations | wall s (load) |",
           "| --- | --- | " + " | ".join("---" for _ in strategies) + " | --- | --- | --- | --- |"]
    for a in names:
        rs = [r for r in recs if r["arm"] == a]
        cells = []
        for s in strategies:
            m, h = mean_ci95([x for r in rs for x in r["strategies"][s]["final"]])
            cells.append(f"{fmt(m)} [{fmt(m - h)}, {fmt(m + h)}]")
        gains = [gain(r, s) for r in rs for s in strategies]
        worse = sum(r["strategies"][s]["worse"] for r in rs for s in strategies)
        loads = ", ".join(f"{r['load'][0]:.0f}–{r['load'][1]:.0f}" for r in rs)
        gm, gh = mean_ci95(gains)
        out.append(f"| {LABEL[a]} | {len(rs)} | " + " | ".join(cells) + f" | {gm:+.1%} [{gm - gh:+.1%}, {gm + gh:+.1%}] | "
                   f"{worse}/{len(gains)} | {statistics.mean(r['evaluations'] for r in rs):.0f} | "
                   f"{statistics.mean(r['wall_s'] for r in rs):.0f} ({loads}) |")
    starts = {s: mean_ci95([x for r in recs if r["arm"] == names[0] for x in r["strategies"][s]["final_start"]])
              for s in strategies}
    out.append(f"| the start (first try), on {LABEL[names[0]]}'s run seeds | – | " + " | ".join(f"{fmt(m)} [{fmt(m - h)}, {fmt(m + h)}]"
                                                        for m, h in starts.values()) + " | – | – | – | – |")
    out += ["", "Evaluations to 90 % of the best known are not given for the soccer world: a point's noise-free "
            "fitness is not known there, and the sessions of the layers are shared between strategies.", ""]
    return out


# -- the report ------------------------------------------------------------------------------------


def fmt(x, nd=3) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def cell(recs: list[dict]) -> dict:
    v = [r["value"] for r in recs]
    m, h = mean_ci95(v) if len(v) > 1 else (v[0], float("nan"))
    hits = [r["to_target"] for r in recs if r["to_target"] is not None]
    return {"n": len(v), "mean": m, "ci": h, "to_target": statistics.median(hits) if hits else None,
            "reached": len(hits), "worse": sum(r["value"] < r["start"] for r in recs),
            "race": statistics.mean(r["race"] for r in recs), "wall": statistics.mean(r["wall_s"] for r in recs),
            "load": [x for r in recs for x in r.get("load", [])]}  # older records have no load


def report(by: dict, lands: list[str], seeds: list[int]) -> list[str]:
    out = []

    def have(arm, land):
        return [by[(arm, land, s)] for s in seeds if (arm, land, s) in by]

    out += ["## Parity: each library through pgrc against the library run directly", "",
            f"Noise-free final value (optimum 1), mean over the seeds; Δ = pgrc − direct, paired by seed; p: "
            f"Wilcoxon signed-rank; agree: p > 0.05 or |Δ| < 0.01. `rec`: pgrc returns the library's own "
            f"recommendation (`selection.rule=recommendation`); `race`: pgrc's defaults (the race, its "
            f"evaluations in the last column).", "",
            "| library | landscape | seeds | direct | pgrc rec | Δ rec | p | agree | pgrc race | Δ race | p | race evals |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    agree_all, total = 0, 0
    for lib, (d_arm, r_arm, c_arm) in PARITY.items():
        for land in lands:
            d, r, c = have(d_arm, land), have(r_arm, land), have(c_arm, land)
            if not d or not r:
                continue
            ds = {x["seed"]: x["value"] for x in d}
            pr = [(ds[x["seed"]], x["value"]) for x in r if x["seed"] in ds]
            diff = np.array([b - a for a, b in pr])
            p = wilcoxon(diff) if len(diff) > 1 else float("nan")
            ok = (math.isfinite(p) and p > 0.05) or abs(float(diff.mean())) < 0.01
            agree_all += ok
            total += 1
            pc = [(ds[x["seed"]], x["value"]) for x in c if x["seed"] in ds]
            dc = np.array([b - a for a, b in pc]) if pc else np.array([])
            pcv = wilcoxon(dc) if len(dc) > 1 else float("nan")
            out.append(f"| {lib} | {land} | {len(pr)} | {fmt(np.mean([a for a, _ in pr]))} | "
                       f"{fmt(np.mean([b for _, b in pr]))} | {diff.mean():+.3f} | {fmt(p)} | {'yes' if ok else '**no**'} | "
                       + (f"{fmt(np.mean([b for _, b in pc]))} | {dc.mean():+.3f} | {fmt(pcv)} | "
                          f"{statistics.mean(x['race'] for x in c):.0f} |" if pc else "– | – | – | – |"))
    out += ["", f"parity: {agree_all} of {total} library × landscape pairs agree", ""]
    rows = []
    for lib, (d_arm, r_arm, _) in PARITY.items():
        for land in lands:
            d, b, r = have(d_arm, land), have(f"{d_arm}-bounded", land), have(r_arm, land)
            if not b or not r:
                continue
            bs, ds = {x["seed"]: x["value"] for x in b}, {x["seed"]: x["value"] for x in d}
            pr = [(bs[x["seed"]], x["value"]) for x in r if x["seed"] in bs]
            diff = np.array([y - x for x, y in pr])
            p = wilcoxon(diff) if len(diff) > 1 else float("nan")
            rows.append(f"| {lib} | {land} | {len(pr)} | {fmt(np.mean(list(ds.values())))} | {fmt(np.mean([x for x, _ in pr]))} | "
                        f"{fmt(np.mean([y for _, y in pr]))} | {diff.mean():+.3f} | {fmt(p)} |")
    if rows:
        out += ["The library run directly with pgrc's scoring of an experiment (`-bounded`: the same draws, but an "
                "experiment outside [0, 1] is a failed one and scores the failure penalty, 0, as a fitness term "
                "outside [0, 1] does in pgrc); Δ = pgrc rec − direct bounded, paired by seed:", "",
                "| library | landscape | seeds | direct | direct bounded | pgrc rec | Δ | p |",
                "| --- | --- | --- | --- | --- | --- | --- | --- |", *rows, ""]

    for crn in (False, True):
        title = "with common random numbers" if crn else "without common random numbers"
        out += [f"## The comparison, {title} (pgrc's defaults: the race)", "",
                "Final value: mean [95 % interval] over the seeds, noise-free, optimum 1; to 90 %: the median "
                "evaluations until the first evaluated point within 90 % of the optimum, over the seeds that got "
                "there (how many); worse: results below the start (noise-free); wall: s per run (shared machine: "
                "an upper bound), with the range of the 1-min load at the runs' starts and ends where it was "
                "recorded.", ""]
        if crn:
            out += [f"{', '.join(LABEL[a] for a in COMPARISON if a in BATCH_ONE)} ask one point per iteration "
                    f"(`batch=1`), which shares its seeds with nothing: with common random numbers they run at "
                    f"`algorithm.batch={CRN_BATCH}`, the points of a round sharing their seeds (a change of the "
                    "library's schedule too: Nevergrad's num_workers, Optuna's trials asked before told).", ""]
        out += ["| optimizer | landscape | seeds | final value | to 90 % | worse than start | race evals | wall s |",
                "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for a in COMPARISON:
            arm = f"{a}-race-crn" if crn else f"{a}-race"
            for land in lands:
                recs = have(arm, land)
                if not recs:
                    continue
                c = cell(recs)
                out.append(f"| {LABEL[a]} | {land} | {c['n']} | {fmt(c['mean'])} [{fmt(c['mean'] - c['ci'])}, "
                           f"{fmt(c['mean'] + c['ci'])}] | {fmt(c['to_target'], 0)} ({c['reached']}/{c['n']}) | "
                           f"{c['worse']}/{c['n']} | {c['race']:.0f} | {c['wall']:.1f}"
                           + (f" ({min(c['load']):.0f}–{max(c['load']):.0f})" if c["load"] else "") + " |")
        out.append("")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--landscapes", nargs="*", default=LANDSCAPES)
    ap.add_argument("--arms", nargs="*", default=None, help=f"default: all of {' '.join(arms())}")
    ap.add_argument("--data", type=Path, default=None, help="where each run's record is kept (and found again)")
    ap.add_argument("--out", type=Path, default=None, help="write DIR/optimizers.md")
    ap.add_argument("--no-run", action="store_true", help="report what --data holds, run nothing")
    ap.add_argument("--workers", type=int, default=1, help="landscapes: runs at once (processes), each run serial; "
                    "soccer: the evaluator's workers of its one run at a time")
    ap.add_argument("--soccer", action="store_true", help="run the soccer world's row (experiment=learn) into --data")
    ap.add_argument("--soccer-data", type=Path, default=None,
                    help="the soccer world's records for the report: a directory (records/*.json) or a .jsonl")
    ap.add_argument("--save", type=Path, default=None, help="write the records reported to this .jsonl file")
    ap.add_argument("--smoke", action="store_true", help="seconds: 1 seed, sep0-near, pycma directly and through pgrc")
    a = ap.parse_args()
    if a.smoke:
        a.seeds, a.landscapes, a.arms = 1, ["sep0-near"], ["pycma-direct", "cmaes-rec"]
    chosen = arms() if a.arms is None else a.arms
    unknown = [x for x in chosen if x not in arms()]
    if unknown:
        raise SystemExit(f"unknown arm(s) {unknown}; valid: {', '.join(arms())}")
    lands = landscapes(a.landscapes)
    seeds = list(range(a.seeds))
    if a.soccer:  # seed by seed, one run at a time (its evaluator's --workers)
        data = a.data or default_out("optimizers_soccer")
        if data.suffix == ".jsonl" and not a.no_run:
            raise SystemExit(f"--data {data}: a .jsonl file of records is read only; add --no-run")
        names = [x for x in (a.arms or COMPARISON)]
        bad = [x for x in names if x not in SOCCER]
        if bad:
            raise SystemExit(f"unknown soccer arm(s) {bad}; valid: {', '.join(SOCCER)}")
        if a.no_run:
            recs = [r for r in records(data) if r["arm"] in names and r["seed"] in seeds]
        else:
            recs = [soccer_run(n, s, data, max(1, a.workers)) for s in seeds for n in names]
        if a.save is not None:
            a.save.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in recs), encoding="utf-8")
        print("\n".join(soccer_report(recs)))
        return
    data = a.data or default_out("optimizers")
    if data.suffix != ".jsonl":
        data.mkdir(parents=True, exist_ok=True)
    elif not a.no_run:
        raise SystemExit(f"--data {data}: a .jsonl file of records is read only; add --no-run")
    load0, t0 = os.getloadavg(), time.perf_counter()
    with tempfile.TemporaryDirectory() as root:
        if not a.no_run:  # seed by seed: a study stopped early has the same seeds in every cell
            jobs = [(arm, name, s) for s in seeds for name in lands for arm in chosen]
            if a.workers <= 1:
                for arm, name, s in jobs:
                    run_arm(arm, lands[name], s, data, Path(root))
            else:
                from concurrent.futures import ProcessPoolExecutor

                with ProcessPoolExecutor(a.workers) as pool:
                    for f in [pool.submit(run_arm, arm, name, s, data, Path(root)) for arm, name, s in jobs]:
                        f.result()
    by = {}
    for r in records(data):
        if r["arm"] in chosen and r["landscape"] in lands and r["seed"] in seeds:
            by[(r["arm"], r["landscape"], r["seed"])] = r
    if a.save is not None:  # every record, one a line: what the report was made from (experiments/results/)
        a.save.write_text("".join(json.dumps(by[k], sort_keys=True) + "\n" for k in sorted(by)), encoding="utf-8")
    body = report(by, list(lands), seeds)
    if a.soccer_data is not None:
        body += soccer_report(records(a.soccer_data))
    print("\n".join(body))
    if a.out is not None:
        commit = ", ".join(sorted({r.get("commit") or "?" for r in by.values()})) or source_commit()
        walls = sum(r["wall_s"] for r in by.values())
        head = ["# Optimizers: each library directly and through pgrc, and the comparison", "",
                f"Generated by `{command_line('optimizers.py')}` (commit {commit}, {platform.machine()}, "
                f"{os.cpu_count()} cores, load {load0[0]:.1f} at the start and {os.getloadavg()[0]:.1f} at the end: "
                f"a shared machine, wall times are upper bounds); {len(by)} runs, {walls / 60:.0f} min of run time "
                f"in all ({(time.perf_counter() - t0) / 60:.0f} min in this invocation). The protocol is in the "
                "study's docstring (experiments/optimizers.py).", ""]
        a.out.mkdir(parents=True, exist_ok=True)
        target = a.out / "optimizers.md"
        old = target.read_text(encoding="utf-8") if target.is_file() else ""
        reading = [BEGIN, "(the reading of these tables, written by hand, goes here)", END]
        if BEGIN in old and END in old:  # the hand-written reading survives a re-generation
            reading = [old[old.index(BEGIN):old.index(END) + len(END)]]
        target.write_text("\n".join(head + reading + [""] + body) + "\n", encoding="utf-8")
        print(f"wrote {a.out / 'optimizers.md'}")


if __name__ == "__main__":
    main()
