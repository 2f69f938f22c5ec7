"""The end of a run: each strategy re-evaluated on fresh seeds, and ``results.json``'s content.

Each strategy's result (the point its last session returned) is re-evaluated on
``final.repeats`` fresh seeds, outside the budget, together with its start (``final.start``) and,
with ``final.candidates`` = N > 1, its N best distinct candidates — all on the same seeds, a
paired comparison. The *optimism* of a strategy is its learning-time estimate minus its
fresh-seed fitness; a result that re-evaluates below its start is flagged ``worse_than_start``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pgrc.config import as_plain
from pgrc.evaluation.experiment import Job
from pgrc.learning import exact
from pgrc.learning.race import FreshSeeds
from pgrc.runs.records import EvaluationRecord, experiment_seed


def final_session(learner: Any, strategy: str) -> Any:
    last = len(learner.strategies[strategy])
    return next(s for s in learner.sessions.values() if s.plan.layer == last and strategy in s.plan.strategies)


def first_session(learner: Any, strategy: str) -> Any:
    return next(s for s in learner.sessions.values() if s.plan.layer == 1 and strategy in s.plan.strategies)


def _candidates(s: Any, n: int) -> list[np.ndarray]:
    if s.result_x is None:
        return []
    out = [s.result_x]
    if n > 1:
        pool = [x for _, x in s.top(n)]
        for x in pool:
            if len(out) == n:
                break
            if not any(np.allclose(x, y, atol=1e-12) for y in out):
                out.append(x)
    return out


def reevaluate(learner: Any) -> dict[str, dict[str, Any]]:
    cfg = learner.cfg
    n = cfg.final.repeats
    if n == 0 or not learner.sessions:
        return {}
    record = any(sk.record_rollouts("final") for sk in learner.sinks)
    fresh, kinds_of, index = FreshSeeds(), {}, {name: si for si, name in enumerate(learner.strategies)}
    last = {name: final_session(learner, name) for name in learner.strategies}
    params: dict[tuple[str, int], dict[str, float]] = {}  # (strategy, point) -> raw values, once per point
    for name in learner.strategies:  # the same seeds for every point of a strategy: a paired comparison
        points = [("candidate", x) for x in _candidates(last[name], cfg.final.candidates)]
        if cfg.final.start:
            points.append(("start", first_session(learner, name).x0))
        kinds_of[name] = points
        params.update({(name, c): learner.space.as_dict(x) for c, (_, x) in enumerate(points)})
        fresh.add(name, [x for _, x in points], [n] * len(points))
    jobs = [Job(tuple(learner.strategies[name]), params[name, c], last[name].weights,
                experiment_seed(cfg.seed, 0, index[name], 0, "final", 0, e), record and e == 0 and c == 0)
            for name, c, e, _ in fresh.items]
    outs = fresh.split(learner.evaluator.run(jobs))
    tried: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for name, points in kinds_of.items():
        for (kind, x), o in zip(points, outs[name]):
            fit = np.array([e.fitness for e in o])
            tried.setdefault(name, {}).setdefault(kind, []).append({
                "x": x, "outs": o, "fitness": float(fit.mean()), "std": float(fit.std(ddof=1)) if n > 1 else 0.0,
            })
    finals = {}
    for name, kinds in tried.items():
        cands = kinds.get("candidate", [])
        if not cands:
            continue
        pick_i = max(range(len(cands)), key=lambda i: cands[i]["fitness"])
        pick = cands[pick_i]
        o, s = pick["outs"], last[name]
        finals[name] = {"fitness": pick["fitness"], "std": pick["std"], "experiments": [e.record() for e in o],
                        "params": learner.space.as_dict(pick["x"])}
        if len(cands) > 1:
            finals[name]["candidates"] = [
                {"params": learner.space.as_dict(c["x"]), "fitness": c["fitness"], "std": c["std"],
                 "chosen": i == pick_i, "experiments": [e.record() for e in c["outs"]]} for i, c in enumerate(cands)]
        if "start" in kinds:
            st = kinds["start"][0]
            finals[name]["start"] = {"fitness": st["fitness"], "std": st["std"],
                                     "params": learner.space.as_dict(st["x"]),
                                     "experiments": [e.record() for e in st["outs"]]}
        rec = EvaluationRecord.from_outcomes(o, s.weights, index=None, layer=s.plan.layer, session="final",
                                             strategies=[name], iteration=0, role="final",
                                             params=finals[name]["params"]).to_dict()
        learner.emit("evaluation", rec, [e.trace for e in o if e.trace is not None and e.trace.frames is not None])
        chosen = f" (candidate {pick_i + 1} of {len(cands)})" if len(cands) > 1 else ""
        start = f"; start {finals[name]['start']['fitness']:.4f}" if "start" in finals[name] else ""
        learner.emit("message", f"final {name}: {pick['fitness']:.4f} ± {pick['std']:.4f} over {n} fresh seeds{chosen}{start}")
    return finals


def _num(v: float) -> float | None:
    return v if v is not None and math.isfinite(v) else None


def _rule(learner: Any) -> str:
    """What froze a parameter the optimizer itself froze: pgrc's evidence rule or the paper's."""
    return "paper" if getattr(learner.plan.optimizer_options, "relevance_rule", "") == "paper" else "evidence"


def failures(learner: Any, name: str, final: dict | None) -> str:
    """Why strategy ``name`` failed as a whole, or '': every experiment of one of its sessions failed,
    or every experiment of its final re-evaluation (``final``) — a behavior that raises each time."""
    for s in learner.sessions.values():
        n, failed, last = (getattr(learner, "session_failures", {}) or {}).get(s.plan.id, (0, 0, ""))
        if name in s.plan.strategies and n and failed == n:
            return (f"strategy {name}: all {n} experiments of session {s.plan.id} (layer {s.plan.layer}) failed, "
                    f"last: {last or 'see evaluations.jsonl'}; it learned nothing there")
    outs = (final or {}).get("experiments") or []
    if outs and all(e.get("status") != "ok" for e in outs):
        return (f"strategy {name}: all {len(outs)} experiments of its final re-evaluation failed, last: "
                f"{outs[-1].get('error') or 'see results.json'}")
    return ""


def assemble(learner: Any, finals: dict, status: str, error: str, wall: float) -> dict[str, Any]:
    strategies = {}
    counts = getattr(learner, "session_failures", {}) or {}
    for name, chain in learner.strategies.items():
        layers, total = {}, 0
        for s in learner.sessions.values():
            if name in s.plan.strategies:
                total += s.used
                n, failed, _ = counts.get(s.plan.id, (0, 0, ""))
                layers[str(s.plan.layer)] = {
                    "session": s.plan.id,
                    "fitness": _num(s.result_fitness),
                    "best_noisy_center": _num(s.best_noisy),
                    "start_fitness": _num(s.start_fitness),
                    "evaluations": s.used,
                    "experiments": n,
                    "failed_experiments": failed,
                    "budget": s.budget,
                    "unspent": s.budget - s.used,
                    "stop": s.stop_reason,
                    "active": [n for n, m, a in zip(learner.space.names, s.mask, s.optimizer.active) if m and a],
                    "frozen": list(s.frozen),
                    # the parameters frozen at the end and where each one's evidence came from (pgrc.learning.exact)
                    "frozen_by": exact.frozen_by(s, learner.space.names, _rule(learner)),
                    "probes": s.exact.probes if s.exact is not None else 0,
                    "race": s.race,
                    "race_cost": dict(s.race_cost),  # its new evaluations and experiments, and those reused
                    **({"handover": s.handover} if s.handover is not None else {}),
                }
        done = [s for s in learner.sessions.values() if name in s.plan.strategies and s.plan.layer == len(chain)]
        best = done[0] if done else None
        entry: dict[str, Any] = {
            "behaviors": chain,
            "fitness": None,
            "learning_fitness": _num(best.result_fitness) if best else None,
            "params": learner.space.as_dict(best.result_x) if best and best.result_x is not None else None,
            "evaluations": total,
            "layers": layers,
        }
        if name in finals:
            f = finals[name]
            entry["fitness"] = f["fitness"]
            entry["params"] = f["params"]
            entry["reevaluation"] = {k: v for k, v in f.items() if k not in ("params", "start")}
            if entry["learning_fitness"] is not None:
                entry["optimism"] = entry["learning_fitness"] - f["fitness"]
            if "start" in f:
                entry["start_fitness"] = f["start"]["fitness"]
                entry["start"] = f["start"]
                entry["gain"] = f["fitness"] - f["start"]["fitness"]
                entry["worse_than_start"] = bool(f["fitness"] < f["start"]["fitness"])
        else:
            entry["fitness"] = entry["learning_fitness"]
        why = failures(learner, name, finals.get(name))
        entry["status"], entry["error"] = ("failed", why) if why else ("ok", "")
        strategies[name] = entry
    broken = [e["error"] for e in strategies.values() if e["status"] == "failed"]
    if status == "ok" and broken:  # a run with a strategy none of whose experiments ran did not succeed
        status, error = "failed", broken[0] + (f" (and {len(broken) - 1} more strategies)" if len(broken) > 1 else "")
    scored = {n: e for n, e in strategies.items() if e["fitness"] is not None}
    best_name = max(scored, key=lambda n: scored[n]["fitness"]) if scored else None
    res: dict[str, Any] = {
        "algorithm": learner.plan.optimizer_name,
        "seed": learner.cfg.seed,
        "scenario": learner.plan.scenario_name,
        "status": status,
        "error": error,
        "evaluations": learner.index,
        "experiments": learner.experiments,
        "failed_experiments": learner.failed_experiments,
        "failed_share": learner.failed_experiments / learner.experiments if learner.experiments else 0.0,
        # what the end-of-session races and the inert probes took of those (pgrc.learning.selection, pgrc.learning.exact)
        "race": {k: sum(s.race_cost.get(k, 0) for s in learner.sessions.values())
                 for k in ("evaluations", "experiments", "reused")},
        "probes": sum(s.exact.probes for s in learner.sessions.values() if s.exact is not None),
        "wall_time": wall,
        "best": {
            "strategy": best_name,
            "fitness": strategies[best_name]["fitness"] if best_name else None,
            "params": strategies[best_name]["params"] if best_name else None,
        },
        "strategies": strategies,
        "config": as_plain(learner.cfg),
    }
    truth = getattr(learner.scenario, "ground_truth", None)
    if callable(truth):
        last = max(learner.layer_terms)
        res["ground_truth"] = truth(learner.strategies, learner.space.names, learner.layer_terms[last])
    return res
