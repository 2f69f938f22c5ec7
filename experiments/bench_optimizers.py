"""PG against PG-RC on the synthetic scenario at the paper's budget (110 + 40 + 240 evaluations).

    python experiments/bench_optimizers.py --seeds 10

For each algorithm variant it prints, over seeds × the five strategies: the median final fitness
(the best strategy re-evaluated on fresh seeds) as a fraction of the known optimum; the median
number of evaluations a strategy spends (its L1 + L2 sessions, then its L3 session) before its
center fitness first reaches 90 % of the optimum; and how many no-effect and effective parameters
its sessions froze. The synthetic world's ground truth comes from results.json.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from pgrc.api import run
from pgrc.config import AlgorithmConfig, FinalConfig, RunConfig
from pgrc.runs.journal import read_jsonl
from pgrc.plugins import load_registry
from pgrc.presets import strategies

from pgrc.commands.bench import Study

STUDY = Study(
    doc="PG against PG-RC on the synthetic scenario at the paper's budget",
    smoke=["--seeds", "1", "--variants", "pg"], expect="final/opt", seeds="--seeds",
)

PAPER = strategies("paper")  # conf/strategies/paper.yaml: S1..S5
UNUSED = {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]}
PAPER_RC = dict(relevance_threshold=0.03, forgetting=0.8, contiguity_threshold=0.75)  # T_r, λ, T_c
PAPER_RULE = dict(relevance_rule="paper", **PAPER_RC)
VARIANTS = {
    "pg": AlgorithmConfig(name="pg"),
    "pgrc paper rule": AlgorithmConfig(name="pgrc", **PAPER_RULE),
    "pgrc warmup=3": AlgorithmConfig(name="pgrc", relevance_warmup=3, **PAPER_RULE),
    "pgrc no contiguity": AlgorithmConfig(name="pgrc", relevance_threshold=0.03, forgetting=0.8, relevance_rule="paper"),
    "pgrc evidence thr=1": AlgorithmConfig(name="pgrc", relevance_rule="evidence", evidence_threshold=1.0, **PAPER_RC),
    "pgrc evidence thr=0.5": AlgorithmConfig(name="pgrc", relevance_rule="evidence", evidence_threshold=0.5, **PAPER_RC),
}


def evaluations_to_target(evals, res, name, target):
    """L1 + L2 evaluations of the strategy's sessions, then L3 evaluations until the target."""
    layers = res["strategies"][name]["layers"]
    before = layers["1"]["evaluations"] + layers["2"]["evaluations"]
    session = layers["3"]["session"]
    n = 0
    for e in evals:
        if e["session"] != session:
            continue
        n += 1
        if e["role"] in ("center", "contiguity") and e["fitness"] >= target:
            return before + n
    return None


def study(name, alg, seeds, registry, root):
    finals, reach, reached = [], [], 0
    frozen_none = frozen_eff = total_none = total_eff = 0
    wall = 0.0
    for seed in seeds:
        cfg = RunConfig(algorithm=alg, strategies=PAPER, extra_parameters=UNUSED, seed=seed, progress=False,
                        final=FinalConfig(repeats=10))
        d = Path(root) / f"{name.replace(' ', '_')}_{seed}"
        t = time.perf_counter()
        res = run(cfg, d, registry=registry)
        wall += time.perf_counter() - t
        truth = res["ground_truth"]
        best = res["best"]
        optimum = truth["strategies"][best["strategy"]]["fitness"]
        finals.append(best["fitness"] / optimum)
        evals = read_jsonl(d / "evaluations.jsonl")
        no_effect = set(truth["no_effect"])
        for sname in PAPER:
            hit = evaluations_to_target(evals, res, sname, 0.9 * truth["strategies"][sname]["fitness"])
            if hit is not None:
                reached += 1
                reach.append(hit)
        sessions = {l["session"]: l for s in res["strategies"].values() for l in s["layers"].values()}
        for sid, l in sessions.items():
            frozen = set(l["frozen"])
            params = set(l["active"]) | frozen
            total_none += len(params & no_effect)
            total_eff += len(params - no_effect)
            frozen_none += len(frozen & no_effect)
            frozen_eff += len(frozen - no_effect)
    pairs = len(seeds) * len(PAPER)
    return {
        "variant": name,
        "final/opt (median)": statistics.median(finals),
        "evals to 90% (median)": statistics.median(reach) if reach else None,
        "reached 90%": f"{reached}/{pairs}",
        "no-effect frozen": f"{frozen_none}/{total_none}",
        "effective frozen": f"{frozen_eff}/{total_eff}",
        "wall s": wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    args = ap.parse_args()
    registry = load_registry()
    rows = []
    with tempfile.TemporaryDirectory() as root:
        for v in args.variants:
            rows.append(study(v, VARIANTS[v], range(args.seeds), registry, root))
    keys = list(rows[0])
    widths = [max(len(k), *(len(_fmt(r[k])) for r in rows)) for k in keys]
    print(" | ".join(k.ljust(w) for k, w in zip(keys, widths)))
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(" | ".join(_fmt(r[k]).ljust(w) for k, w in zip(keys, widths)))


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3f}"
    return "–" if v is None else str(v)


if __name__ == "__main__":
    main()
