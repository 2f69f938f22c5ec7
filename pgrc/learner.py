"""The layered PG / PG-RC learner: sessions, budgets, center evaluations, contiguity, results.

This is Fig. 1 of Cherubini et al. (2010) run layer by layer (§5): every session of a layer makes
one iteration (policies → gradient → step → center evaluation), then contiguity lets each session
try the near sessions' points (Fig. 1, lines 24–34). The best center of a session seeds the
sessions of the next layer that extend its prefix. Budgets are counted in evaluations per
session per layer, and every evaluation counts: policies, centers and contiguity trials.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import RunConfig, validate
from .errors import ConfigError, TooManyFailures
from .experiment import Job, Outcome, RunnerSpec
from .layers import SessionPlan, plan_layers, space_groups
from .params import Parameter, ParameterGroup, ParameterSpace
from .plugins import Registry
from .sinks import RunInfo, Sink
from .start import resolve_start, write_best_params

ROLE_CODES = {"policy": 0, "center": 1, "contiguity": 2, "final": 3}


def experiment_seed(run_seed: int, layer: int, session: int, iteration: int, role: str, index: int, repeat: int) -> int:
    """The seed of one experiment, from its coordinates only (DESIGN §2, seeds)."""
    ss = np.random.SeedSequence(run_seed, spawn_key=(layer, session, iteration, ROLE_CODES[role], index, repeat))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


@dataclass
class Session:
    plan: SessionPlan
    mask: np.ndarray  # parameters it learns
    budget: int
    optimizer: Any
    weights: dict[str, float]
    used: int = 0
    iteration: int = 0
    center_fitness: float = float("nan")
    best_x: np.ndarray | None = None
    best_fitness: float = -math.inf
    stop_reason: str = ""
    frozen: list[str] = field(default_factory=list)

    @property
    def running(self) -> bool:
        return not self.stop_reason

    top: list = field(default_factory=list)  # [(fitness, x)] of the best distinct points, best first
    keep: int = 1

    def consider(self, x: np.ndarray, fitness: float) -> None:
        if fitness > self.best_fitness:
            self.best_fitness, self.best_x = fitness, np.array(x, float)
        if self.keep > 1 and math.isfinite(fitness):
            same = next((i for i, (_, y) in enumerate(self.top) if np.array_equal(y, x)), None)
            if same is not None:
                if fitness <= self.top[same][0]:
                    return
                del self.top[same]
            self.top.append((fitness, np.array(x, float)))
            self.top.sort(key=lambda t: -t[0])
            del self.top[self.keep:]

    def candidates(self) -> list[np.ndarray]:
        """The points final re-evaluation tries, best learning fitness first (the best point alone
        unless ``final.candidates`` > 1)."""
        if self.best_x is None:
            return []
        return [x for _, x in self.top] if self.keep > 1 and self.top else [self.best_x]


class Learner:
    """Build from a ``RunConfig`` and a plugin ``Registry``; ``run()`` returns results.json's content."""

    def __init__(self, cfg: RunConfig, registry: Registry, run_dir: str | Path, sinks: list[Sink] = ()) -> None:
        validate(cfg)
        self.cfg, self.registry, self.run_dir = cfg, registry, Path(run_dir)
        self.sinks = list(sinks)
        scenario_cls = registry.scenario(cfg.scenario.name)
        self.world = scenario_cls.world
        try:
            self.scenario = scenario_cls(**dict(cfg.scenario.options))
        except TypeError as exc:
            raise ConfigError(f"scenario '{cfg.scenario.name}': bad option ({exc})") from None
        self.strategies = {n: list(c) for n, c in cfg.strategies.items()}
        self.behavior_cls = {}
        for name, chain in self.strategies.items():
            for b in chain:
                try:
                    self.behavior_cls[b] = registry.behavior(b, self.world)
                except Exception as exc:
                    raise ConfigError(f"strategies.{name}: {exc}") from None
        groups_of = {b: tuple(c.groups) for b, c in self.behavior_cls.items()}
        self.layers = plan_layers(self.strategies, groups_of)
        for layer in cfg.layers or []:
            if not 1 <= layer <= len(self.layers):
                raise ConfigError(f"layers: {layer} is not a layer of these strategies; valid: 1..{len(self.layers)}")
        groups = self._groups(space_groups(self.strategies, groups_of))
        self.space = ParameterSpace.from_groups(groups, cfg.algorithm.eps)
        x0, self.start = resolve_start(cfg.start, self.space, getattr(self.scenario, "starts", None))
        self.x0 = self.space.to_unit(x0)  # the first layer's sessions start here
        self.layer_terms = {lp.layer: self._terms_for(lp.layer) for lp in self.layers}
        self.optimizer_cls = registry.optimizers.get(cfg.algorithm.name)
        self.contiguity = cfg.algorithm.contiguity_threshold  # T_c, None = off
        spec = RunnerSpec(cfg.scenario.name, dict(cfg.scenario.options), tuple(cfg.plugins), cfg.faults.failure_penalty)
        factory = registry.evaluators.get(cfg.evaluator.name)
        self.evaluator = factory(spec, registry if cfg.evaluator.name == "serial" else None, workers=cfg.evaluator.workers)
        self.index = 0  # evaluations so far
        self.experiments = 0
        self.failed_experiments = 0
        self.sessions: dict[str, Session] = {}

    # -- set-up helpers --------------------------------------------------------------------

    def _groups(self, names: list[str]) -> list[ParameterGroup]:
        """The groups the strategies read, with ``extra_parameters`` appended (paper: θ_BK,24)."""
        extra = self.cfg.extra_parameters
        for g in extra:
            if g not in names:
                raise ConfigError(f"extra_parameters.{g}: no behavior of the strategies reads group '{g}'; "
                                  f"groups read: {', '.join(names)}")
        out = []
        for name in names:
            group = self.registry.group(name, self.world)
            if name in extra:
                added = []
                for i, spec in enumerate(extra[name]):
                    spec = dict(spec)
                    try:
                        added.append(Parameter(**spec))
                    except TypeError as exc:
                        raise ConfigError(f"extra_parameters.{name}[{i}]: {exc}; keys: name, low, high, init, eps") from None
                group = ParameterGroup(group.name, group.world, group.parameters + tuple(added), group.doc)
            out.append(group)
        return out

    def _terms_for(self, layer: int) -> dict[str, float]:
        names = self.cfg.fitness.layers.get(str(layer))
        if not names:
            roles = {self.behavior_cls[b].role for chain in self.strategies.values() for b in chain[:layer]}
            names = [n for n in self.registry.terms.names(self.world) if self.registry.term(n, self.world).role in roles]
        for n in names:
            self.registry.term(n, self.world)  # unknown term → PluginError with the known ones
        return {n: float(self.cfg.fitness.weights.get(n, 1.0)) for n in names}

    def _optimizer(self, x0: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> Any:
        a = self.cfg.algorithm
        opts: dict[str, Any] = {"eta": a.eta, "policies_factor": a.policies_factor}
        for key in ("relevance_threshold", "forgetting"):
            if getattr(a, key) is not None:
                opts[key] = getattr(a, key)
        if a.name != "pg":
            opts["relevance_warmup"] = a.relevance_warmup
            opts["relevance_rule"] = a.relevance_rule
            opts["evidence_threshold"] = a.evidence_threshold
        try:
            return self.optimizer_cls(x0, self.space.eps, mask, rng, **opts)
        except TypeError as exc:
            raise ConfigError(f"algorithm '{a.name}' does not take these options: {exc}") from None

    def _mask(self, plan: SessionPlan) -> np.ndarray:
        """The parameters a session learns: its groups, if its layer is learned at all."""
        if self.cfg.layers is not None and plan.layer not in self.cfg.layers:
            return np.zeros(len(self.space), bool)
        return np.array([n.split(".", 1)[0] in plan.learn_groups for n in self.space.names])

    def _budget(self, plan: SessionPlan) -> int:
        """budget.factor · k_layer evaluations (paper 10·k), at least the start point's one."""
        return max(1, int(round(self.cfg.budget.factor * int(self._mask(plan).sum()))))

    def _session(self, plan: SessionPlan) -> Session:
        mask = self._mask(plan)
        parent = self.sessions.get(plan.parent) if plan.parent else None
        x0 = parent.best_x if parent is not None and parent.best_x is not None else self.x0.copy()
        rng = np.random.default_rng(np.random.SeedSequence(self.cfg.seed, spawn_key=(plan.layer, plan.index, 1 << 20)))
        return Session(plan, mask, self._budget(plan), self._optimizer(x0, mask, rng), self.layer_terms[plan.layer],
                       keep=self.cfg.final.candidates)

    # -- evaluation ------------------------------------------------------------------------

    def _evaluate(self, requests: list[tuple[Session, np.ndarray, str, int]]) -> list[dict[str, Any]]:
        """Evaluate (session, point, role, index-in-role) requests in one evaluator batch."""
        jobs = []
        for s, x, role, k in requests:
            params = self.space.as_dict(x)
            record = any(sk.record_rollouts(role) for sk in self.sinks)
            for r in range(self.cfg.repeats):
                seed = experiment_seed(self.cfg.seed, s.plan.layer, s.plan.index, s.iteration, role, k, r)
                jobs.append(Job(s.plan.prefix, params, s.weights, seed, record))
        outcomes = self.evaluator.run(jobs)
        records = []
        for n, (s, x, role, k) in enumerate(requests):
            outs = outcomes[n * self.cfg.repeats : (n + 1) * self.cfg.repeats]
            rec = self._record(s, x, role, outs)
            s.used += 1
            records.append(rec)
            self._emit("evaluation", rec, [o.trace for o in outs if o.trace is not None])
            self._count_failures(outs)
        return records

    def _record(self, s: Session, x: np.ndarray, role: str, outs: list[Outcome]) -> dict[str, Any]:
        fitness = float(np.mean([o.fitness for o in outs]))
        term_names = s.weights.keys()
        terms = {t: float(np.mean([o.terms.get(t) or 0.0 for o in outs])) for t in term_names}
        failed = [o for o in outs if o.status != "ok"]
        rec = {
            "index": self.index,
            "layer": s.plan.layer,
            "session": s.plan.id,
            "strategies": list(s.plan.strategies),
            "iteration": s.iteration,
            "role": role,
            "params": self.space.as_dict(x),
            "fitness": fitness,
            "terms": terms,
            "experiments": [o.record() for o in outs],
            "status": "failed" if failed else "ok",
            "error": failed[0].error if failed else "",
        }
        self.index += 1
        return rec

    def _count_failures(self, outs: list[Outcome]) -> None:
        self.experiments += len(outs)
        self.failed_experiments += sum(o.status != "ok" for o in outs)
        f = self.cfg.faults
        if self.experiments >= f.min_experiments and self.failed_experiments > f.max_failure_rate * self.experiments:
            raise TooManyFailures(
                f"{self.failed_experiments} of {self.experiments} experiments failed, more than "
                f"faults.max_failure_rate={f.max_failure_rate}; last error: {outs[-1].error or 'see evaluations.jsonl'}"
            )

    def _emit(self, method: str, *args: Any) -> None:
        for sink in list(self.sinks):
            try:
                getattr(sink, method)(*args)
            except Exception as exc:  # a sink never stops learning
                self.sinks.remove(sink)
                for other in self.sinks:
                    try:
                        other.message(f"sink {type(sink).__name__} failed in {method} and was dropped: {exc}")
                    except Exception:
                        pass

    # -- the algorithm -----------------------------------------------------------------------

    def run(self) -> dict[str, Any]:
        t0 = time.perf_counter()
        self._emit("open", self._run_info())
        status, error = "ok", ""
        try:
            for lp in self.layers:
                self._run_layer([self._register(self._session(p)) for p in lp.sessions])
            finals = self._reevaluate()
        except TooManyFailures as exc:
            status, error, finals = "stopped", str(exc), {}
        except KeyboardInterrupt:
            status, error, finals = "interrupted", "interrupted by the user", {}
        finally:
            self.evaluator.close()
        results = self._results(finals, status, error, time.perf_counter() - t0)
        self._emit("close", results)  # results.json is written whatever happened
        write_best_params(self.run_dir, results)
        if status == "interrupted":
            raise KeyboardInterrupt
        if status != "ok":
            raise TooManyFailures(error)
        return results

    def _register(self, s: Session) -> Session:
        self.sessions[s.plan.id] = s
        return s

    def _run_layer(self, sessions: list[Session]) -> None:
        # Iteration 0: the start point's center evaluation (the "before" of the learning curve).
        for s, rec in zip(sessions, self._evaluate([(s, s.optimizer.x, "center", 0) for s in sessions])):
            s.center_fitness = rec["fitness"]
            s.consider(s.optimizer.x, rec["fitness"])
            if not s.mask.any():
                s.stop_reason = "nothing to learn at this layer"
        while True:
            stepping = [s for s in sessions if s.running and self._can_iterate(s)]
            if not stepping:
                break
            steps = self._iterate(stepping)
            clusters = self._contiguity(stepping) if self.contiguity is not None else {}
            for s in stepping:
                self._emit("iteration", self._iteration_record(s, steps[s.plan.id], clusters.get(s.plan.id, [])))

    def _can_iterate(self, s: Session) -> bool:
        if s.optimizer.converged:
            s.stop_reason = "converged: every parameter frozen"
            return False
        if s.used + s.optimizer.num_policies() + 1 > s.budget:
            s.stop_reason = "budget spent"
            return False
        return True

    def _iterate(self, sessions: list[Session]) -> dict[str, Any]:
        asked = {s.plan.id: s.optimizer.ask() for s in sessions}
        for s in sessions:
            s.iteration += 1
        reqs = [(s, x, "policy", k) for s in sessions for k, x in enumerate(asked[s.plan.id])]
        records = self._evaluate(reqs)
        steps, pos = {}, 0
        for s in sessions:
            n = len(asked[s.plan.id])
            steps[s.plan.id] = s.optimizer.tell([r["fitness"] for r in records[pos : pos + n]])
            pos += n
            for j in steps[s.plan.id].newly_frozen:
                s.frozen.append(self.space.names[j])
        for s, rec in zip(sessions, self._evaluate([(s, s.optimizer.x, "center", 0) for s in sessions])):
            s.center_fitness = rec["fitness"]
            s.consider(s.optimizer.x, rec["fitness"])
        return steps

    def _contiguity(self, sessions: list[Session]) -> dict[str, list[str]]:
        """C(v, w) = 1/(1 + d), d over the layer's learned parameters; try P_v, keep the best."""
        layer_mask = np.any([s.mask for s in sessions], axis=0)
        clusters: dict[str, list[str]] = {}
        reqs = []
        centers = {s.plan.id: s.optimizer.x.copy() for s in sessions}
        for v in sessions:
            cluster = []
            for w in sessions:
                if w is v:
                    continue
                d = float(np.linalg.norm(centers[v.plan.id][layer_mask] - centers[w.plan.id][layer_mask]))
                if 1.0 / (1.0 + d) > self.contiguity:
                    cluster.append((d, w))
            cluster.sort(key=lambda t: t[0])
            room = v.budget - v.used
            cluster = cluster[: max(room, 0)]
            clusters[v.plan.id] = [w.plan.id for _, w in cluster]
            for k, (_, w) in enumerate(cluster):
                x = centers[v.plan.id].copy()
                x[layer_mask] = centers[w.plan.id][layer_mask]  # w's learned values, v's inherited ones
                reqs.append((v, x, "contiguity", k))
        if reqs:
            for (v, x, _, _), rec in zip(reqs, self._evaluate(reqs)):
                v.consider(x, rec["fitness"])
                if rec["fitness"] > v.center_fitness:
                    v.center_fitness = rec["fitness"]
                    v.optimizer.set_center(x)
        return clusters

    def _iteration_record(self, s: Session, step: Any, cluster: list[str]) -> dict[str, Any]:
        names = [n for n, m in zip(self.space.names, s.mask) if m]
        idx = [self.space.index(n) for n in names]
        raw = self.space.to_raw(s.optimizer.x)
        return {
            "layer": s.plan.layer,
            "session": s.plan.id,
            "strategies": list(s.plan.strategies),
            "iteration": s.iteration,
            "center": {n: float(raw[i]) for n, i in zip(names, idx)},
            "center_fitness": s.center_fitness,
            "gradient": {n: float(step.gradient[i]) for n, i in zip(names, idx)},
            "relevance": {n: (None if math.isnan(step.relevance[i]) else float(step.relevance[i])) for n, i in zip(names, idx)},
            "active": [n for n, i in zip(names, idx) if step.active[i]],
            "frozen": list(s.frozen),
            "cluster": cluster,
            "evaluations_used": s.used,
            "budget": s.budget,
        }

    # -- results -----------------------------------------------------------------------------

    def _final_session(self, strategy: str) -> Session:
        last = len(self.strategies[strategy])
        return next(s for s in self.sessions.values() if s.plan.layer == last and strategy in s.plan.strategies)

    def _reevaluate(self) -> dict[str, dict[str, Any]]:
        """Each strategy's best point on ``final.repeats`` fresh seeds, outside the budget.

        With ``final.candidates`` = N > 1, the N best distinct centers of the strategy's last
        session are each re-evaluated on the same fresh seeds and the one with the best mean is the
        strategy's result (the best noisy center alone is an optimistic pick); every candidate's
        experiments are kept in ``results.json``. Sinks that want ``final`` rollouts get the first
        repeat of each strategy's first candidate recorded."""
        n = self.cfg.final.repeats
        if n == 0:
            return {}
        record = any(sk.record_rollouts("final") for sk in self.sinks)
        jobs, slots = [], []
        for si, name in enumerate(self.strategies):
            s = self._final_session(name)
            for ci, x in enumerate(s.candidates()):
                params = self.space.as_dict(x)
                slots.append((name, ci, x, len(jobs)))
                for r in range(n):  # the same seeds for every candidate: a paired comparison
                    seed = experiment_seed(self.cfg.seed, 0, si, 0, "final", 0, r)
                    jobs.append(Job(tuple(self.strategies[name]), params, s.weights, seed, record and r == 0 and ci == 0))
        outs = self.evaluator.run(jobs)
        tried: dict[str, list[dict[str, Any]]] = {}
        for name, ci, x, start in slots:
            o = outs[start : start + n]
            fit = np.array([e.fitness for e in o])
            tried.setdefault(name, []).append({
                "x": x, "outs": o, "fitness": float(fit.mean()), "std": float(fit.std(ddof=1)) if n > 1 else 0.0,
            })
        finals = {}
        for name, cands in tried.items():
            pick_i = max(range(len(cands)), key=lambda i: cands[i]["fitness"])
            pick = cands[pick_i]
            o, s = pick["outs"], self._final_session(name)
            finals[name] = {
                "fitness": pick["fitness"],
                "std": pick["std"],
                "experiments": [e.record() for e in o],
                "params": self.space.as_dict(pick["x"]),
            }
            if len(cands) > 1:
                finals[name]["candidates"] = [
                    {"params": self.space.as_dict(c["x"]), "fitness": c["fitness"], "std": c["std"],
                     "chosen": i == pick_i, "experiments": [e.record() for e in c["outs"]]} for i, c in enumerate(cands)
                ]
            rec = {
                "index": None, "layer": s.plan.layer, "session": "final", "strategies": [name], "iteration": 0,
                "role": "final", "params": finals[name]["params"], "fitness": finals[name]["fitness"],
                "terms": {t: float(np.mean([e.terms.get(t) or 0.0 for e in o])) for t in s.weights},
                "experiments": finals[name]["experiments"],
                "status": "failed" if any(e.status != "ok" for e in o) else "ok",
                "error": next((e.error for e in o if e.error), ""),
            }
            self._emit("evaluation", rec, [e.trace for e in o if e.trace is not None and e.trace.frames is not None])
            chosen = f" (candidate {pick_i + 1} of {len(cands)})" if len(cands) > 1 else ""
            self._emit("message", f"final {name}: {pick['fitness']:.4f} ± {pick['std']:.4f} over {n} fresh seeds{chosen}")
        return finals

    def _results(self, finals: dict, status: str, error: str, wall: float) -> dict[str, Any]:
        strategies = {}
        for name, chain in self.strategies.items():
            layers = {}
            total = 0
            for s in self.sessions.values():
                if name in s.plan.strategies:
                    total += s.used
                    layers[str(s.plan.layer)] = {
                        "session": s.plan.id,
                        "fitness": s.best_fitness,
                        "evaluations": s.used,
                        "budget": s.budget,
                        "unspent": s.budget - s.used,
                        "stop": s.stop_reason,
                        "active": [n for n, m, a in zip(self.space.names, s.mask, s.optimizer.active) if m and a],
                        "frozen": list(s.frozen),
                    }
            done = [s for s in self.sessions.values() if name in s.plan.strategies and s.plan.layer == len(chain)]
            best = done[0] if done else None
            entry = {
                "behaviors": chain,
                "fitness": None,
                "learning_fitness": best.best_fitness if best else None,
                "params": self.space.as_dict(best.best_x) if best and best.best_x is not None else None,
                "evaluations": total,
                "layers": layers,
            }
            if name in finals:
                entry["fitness"] = finals[name]["fitness"]
                entry["params"] = finals[name]["params"]
                entry["reevaluation"] = {k: v for k, v in finals[name].items() if k != "params"}
            else:
                entry["fitness"] = entry["learning_fitness"]
            strategies[name] = entry
        scored = {n: e for n, e in strategies.items() if e["fitness"] is not None}
        best_name = max(scored, key=lambda n: scored[n]["fitness"]) if scored else None
        res: dict[str, Any] = {
            "algorithm": self.cfg.algorithm.name,
            "seed": self.cfg.seed,
            "scenario": self.cfg.scenario.name,
            "status": status,
            "error": error,
            "evaluations": self.index,
            "experiments": self.experiments,
            "failed_experiments": self.failed_experiments,
            "wall_time": wall,
            "start": self.start,
            "best": {
                "strategy": best_name,
                "fitness": strategies[best_name]["fitness"] if best_name else None,
                "params": strategies[best_name]["params"] if best_name else None,
            },
            "strategies": strategies,
            "config": dataclasses.asdict(self.cfg),
        }
        truth = getattr(self.scenario, "ground_truth", None)
        if callable(truth):
            last = max(self.layer_terms)
            res["ground_truth"] = truth(self.strategies, self.space.names, self.layer_terms[last])
        return res

    def _run_info(self) -> RunInfo:
        layers = []
        for lp in self.layers:
            layers.append({
                "layer": lp.layer,
                "terms": self.layer_terms[lp.layer],
                "sessions": [{"id": p.id, "strategies": p.strategies, "prefix": list(p.prefix), "groups": p.learn_groups,
                              "budget": self._budget(p)} for p in lp.sessions],
            })
        params = {n: {"low": float(lo), "high": float(hi), "init": float(i)}
                  for n, lo, hi, i in zip(self.space.names, self.space.low, self.space.high, self.space.init)}
        return RunInfo(self.run_dir, self.cfg.algorithm.name, self.cfg.seed, self.scenario, self.strategies,
                       layers, params, self.cfg.algorithm.relevance_threshold)
