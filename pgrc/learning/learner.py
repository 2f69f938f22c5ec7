"""The layered learner: Fig. 1 of Cherubini et al. (2010) run layer by layer (§5).

Every session of a layer makes one iteration at a time (ask → evaluate → tell → center), then
contiguity lets each session try the near sessions' points; when a session's budget is spent it
races its candidates (``pgrc.learning.selection``) and the point it returns seeds the sessions of the next
layer that extend its prefix. Budgets are counted in evaluations per session per layer, and every
evaluation counts: policies, centers, contiguity trials and the race.

The pieces: ``pgrc.learning.planning`` (what to run, checked up front), ``pgrc.learning.session`` (one optimizer
run and its result), ``pgrc.learning.selection`` (the race, the hand-over), ``pgrc.learning.contiguity``,
``pgrc.learning.results`` (final re-evaluation, results.json), ``pgrc.runs.records`` (the records and the
experiment seeds).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from pgrc.config import RunConfig
from pgrc.errors import ConfigError, PgrcError, PluginError, TooManyFailures, one_line
from pgrc.evaluation.experiment import Job, Outcome, RunnerSpec
from pgrc.learning import contiguity, exact, results
from pgrc.learning.layers import SessionPlan
from pgrc.learning.planning import Plan, make_plan
from pgrc.learning.selection import Selection
from pgrc.learning.session import Request, Session
from pgrc.learning.start import write_best_params
from pgrc.plugins import Registry
from pgrc.runs import interrupt
from pgrc.runs.records import EvaluationRecord, IterationRecord, experiment_seed
from pgrc.runs.sinks import RunInfo, Sink, SinkError


class Learner(Selection):
    """Build from a ``RunConfig`` and a plugin ``Registry``; ``run()`` returns results.json's content."""

    def __init__(self, cfg: RunConfig, registry: Registry, run_dir: str | Path, sinks: list[Sink] = (),
                 plan: Plan | None = None) -> None:
        self.plan = plan if plan is not None else make_plan(cfg, registry)  # a caller's plan of cfg, or made here
        self.cfg, self.registry, self.run_dir = cfg, registry, Path(run_dir)
        self.sinks = [s for s in sinks if s is not None]
        self.space, self.strategies, self.scenario = self.plan.space, self.plan.strategies, self.plan.scenario
        self.start = self.plan.start_info
        self.x0 = self.space.to_unit(self.plan.start)  # the first layer's sessions start here (pgrc/learning/start.py)
        self.layers, self.layer_terms = self.plan.layers, self.plan.layer_terms
        self.contiguity = self.plan.contiguity  # T_c, None = off (or the optimizer takes no foreign points)
        spec = RunnerSpec(self.plan.scenario_name, dict(self.plan.scenario_options), tuple(cfg.plugins),
                          cfg.faults.failure_penalty)
        try:
            self.evaluator = self.plan.evaluator_factory(spec, registry, **self.plan.evaluator_options)
        except (ConfigError, PluginError):
            raise
        except TypeError as exc:
            raise ConfigError(f"evaluator '{self.plan.evaluator_name}': bad option ({exc})") from None
        self.index = 0  # evaluations so far
        #: what a resumed run's journal already holds (pgrc.api.run sets it): (evaluations, iterations);
        #: the sinks get those records again, marked ``replayed: True``, so an appending sink skips them
        self.held = (0, 0)
        self._iterations_sent = 0
        self.experiments = 0
        self.failed_experiments = 0
        #: per session id: [experiments, failed ones, the last failure's error] (results.json's status)
        self.session_failures: dict[str, list] = {}
        self.sessions: dict[str, Session] = {}
        self.adopted: dict[str, str] = {}  # this iteration's contiguity adoptions: session -> source session
        # inert probes need experiments that replay their seed: common random numbers, a simulator
        self.seeded = bool(getattr(self.plan.evaluator_factory, "replays_seeds", True))  # False: a robot, a person
        self.replays = bool(cfg.common_random_numbers) and self.seeded
        self.prevalence = exact.Prevalence()

    # -- sessions ----------------------------------------------------------------------------

    def _session(self, sp: SessionPlan) -> Session:
        mask = self.plan.mask(sp)
        parent = self.sessions.get(sp.parent) if sp.parent else None
        if parent is not None and parent.result_x is not None:
            x0 = parent.result_x
        else:
            x0 = self.x0.copy()
        s = Session(sp, mask, self.plan.budgets[sp.id], self.plan.reserves[sp.id],
                    self._optimizer(sp, x0, mask), self.layer_terms[sp.layer], np.array(x0, float))
        s.exact = self._exactness(s)
        self.sessions[sp.id] = s
        return s

    def _exactness(self, s: Session) -> exact.Exactness | None:
        """What the session's optimizer may be told exactly (``pgrc.learning.exact``), and the frozen set of
        ``start.from=RUN_DIR`` it starts with."""
        kinds = frozenset(getattr(s.optimizer, "exact_relevance", ()))
        if not self.replays:
            kinds -= {"inert"}
        if not kinds:
            return None
        o = self.plan.optimizer_options
        rng = np.random.default_rng(np.random.SeedSequence(self.cfg.seed, spawn_key=(s.plan.layer, s.plan.index, 1 << 21)))
        ex = exact.Exactness(list(self.space.names), s.mask.copy(), kinds, int(s.budget * float(o.inert_share)),
                             int(o.inert_recheck), rng, self.prevalence)
        source = self.start.get("source") or {}
        if "transfer" in kinds and source.get("frozen"):
            ex.transfer(s.optimizer, source["frozen"], str(source.get("run")))
        return ex

    def _optimizer(self, sp: SessionPlan, x0: np.ndarray, mask: np.ndarray) -> Any:
        rng = np.random.default_rng(np.random.SeedSequence(self.cfg.seed, spawn_key=(sp.layer, sp.index, 1 << 20)))
        opt = self.plan.make_optimizer(x0, mask, rng)
        opt.budget = max(0, self.plan.budgets[sp.id] - self.plan.reserves[sp.id] - 1)  # Optimizer.budget
        return opt

    # -- evaluation ------------------------------------------------------------------------

    def _seed(self, req: Request, r: int) -> int:
        s = req.session
        it = s.iteration if req.seed_iteration is None else req.seed_iteration
        role, index = req.role, req.index
        if self.cfg.common_random_numbers and role in ("policy", "center", "contiguity", "probe"):
            role, index = "policy", 0  # what an iteration compares shares its seeds: policies, center, trials
        return experiment_seed(self.cfg.seed, s.plan.layer, s.plan.index, it, role, index, r)

    def _evaluate(self, requests: list[Request]) -> list[dict[str, Any]]:
        """Evaluate requests in one evaluator batch; each is journaled and counted."""
        jobs, weighed = [], []
        for req in requests:
            params = self.space.as_dict(req.x)
            record = any(sk.record_rollouts(req.role) for sk in self.sinks)
            chains = self._chains(req)
            weighed.append(chains[0][1] if req.weights is None and req.chain is None else req.weights)
            for r, (chain, weights) in enumerate(chains):
                jobs.append(Job(chain, params, weights, self._seed(req, r), record))
        outcomes = self.evaluator.run(jobs)
        records = []
        n = self.cfg.repeats
        with interrupt.deferred():  # a signal waits until the batch is counted and journaled
            for i, req in enumerate(requests):
                outs = outcomes[i * n : (i + 1) * n]
                rec = self._record(req.session, req.x, req.role, outs, weighed[i])
                req.session.used += 1
                records.append(rec)
                if req.session.exact is not None:
                    req.session.exact.note(outs, self.space.names)
                if req.role == "center":  # what an inert probe compares with (pgrc.learning.exact)
                    req.session.center_ref = (np.array(req.x, float), req.session.iteration, rec["experiments"])
                self.emit("evaluation", rec, [o.trace for o in outs if o.trace is not None])
                self._count_failures(outs, req.session)
        return records

    def _chains(self, req: Request) -> list[tuple[tuple[str, ...], dict[str, float]]]:
        """Per experiment of ``req``: the chain it runs and the terms it scores. A session's own prefix
        and terms; with ``fitness.whole_chain`` a session that does not end its chain runs its
        strategies' whole chains instead, every term scored, in turn — experiment ``r`` of seed
        iteration ``t`` runs strategy ``(t · repeats + r)`` mod their number, the same for every point
        an iteration (or a race's evaluation) compares, so its pairs stay paired."""
        s, n = req.session, self.cfg.repeats
        if req.chain is not None:
            return [(tuple(req.chain), req.weights if req.weights is not None else s.weights)] * n
        if not self.cfg.fitness.whole_chain or self._ends_chain(s):
            return [(tuple(s.plan.prefix), req.weights if req.weights is not None else s.weights)] * n
        names = sorted(s.plan.strategies)
        t = s.iteration if req.seed_iteration is None else req.seed_iteration
        out = []
        for r in range(n):
            chain = tuple(self.strategies[names[(t * n + r) % len(names)]])
            out.append((chain, self.layer_terms[len(chain)]))
        return out

    def _record(self, s: Session, x: np.ndarray, role: str, outs: list[Outcome],
                weights: dict[str, float] | None = None) -> dict[str, Any]:
        rec = EvaluationRecord.from_outcomes(
            outs, s.weights if weights is None else weights, index=self.index, layer=s.plan.layer, session=s.plan.id,
            strategies=list(s.plan.strategies), iteration=s.iteration, role=role, params=self.space.as_dict(x))
        self.index += 1
        return rec.to_dict()

    def _count_failures(self, outs: list[Outcome], session: Session | None = None) -> None:
        self.experiments += len(outs)
        self.failed_experiments += sum(o.status != "ok" for o in outs)
        if session is not None:
            counts = self.session_failures.setdefault(session.plan.id, [0, 0, ""])
            bad = [o for o in outs if o.status != "ok"]
            counts[0] += len(outs)
            counts[1] += len(bad)
            counts[2] = bad[-1].error if bad else counts[2]
        f = self.cfg.faults
        if self.experiments >= f.min_experiments and self.failed_experiments > f.max_failure_rate * self.experiments:
            raise TooManyFailures(
                f"{self.failed_experiments} of {self.experiments} experiments failed, more than "
                f"faults.max_failure_rate={f.max_failure_rate}; last error: {outs[-1].error or 'see evaluations.jsonl'}"
            )

    def emit(self, method: str, *args: Any) -> None:
        if method == "evaluation" and args[0].get("index") is not None and args[0]["index"] < self.held[0]:
            args = ({**args[0], "replayed": True}, *args[1:])
        elif method == "iteration":
            self._iterations_sent += 1
            if self._iterations_sent <= self.held[1]:
                args = ({**args[0], "replayed": True}, *args[1:])
        failed: SinkError | None = None
        for sink in list(self.sinks):
            try:
                getattr(sink, method)(*args)
            except Exception as exc:  # a sink never stops learning, unless learning needs it (the journal)
                if getattr(sink, "required", False):
                    failed = failed or SinkError(
                        f"{_sink_name(sink)} failed in {method}: {one_line(exc)}; the run stopped there (once "
                        f"that is fixed, e.g. space freed, continue it with 'pgrc-resume {self.run_dir}')")
                    if method != "close":
                        raise failed from None
                    continue
                self.sinks.remove(sink)
                for other in self.sinks:
                    try:
                        other.message(f"sink {type(sink).__name__} failed in {method} and was dropped: {exc}")
                    except Exception:
                        pass
        if failed is not None:
            raise failed from None

    # -- the algorithm -----------------------------------------------------------------------

    def run(self) -> dict[str, Any]:
        t0 = time.perf_counter()
        self.emit("open", self._run_info())
        for m in self.plan.messages:
            self.emit("message", m)
        if not self.seeded and (self.start.get("source") or {}).get("kind") == "default":
            self.emit("message", "pgrc: experiments are scored outside and learning starts from the world's "
                       "defaults (⁰X); to start from a simulated run's result, as the paper's robot did: start.from=RUN_DIR")
        status, error, finals, fault = "ok", "", {}, None
        try:
            for lp in self.layers:
                self._run_layer([self._session(p) for p in lp.sessions])
            finals = results.reevaluate(self)
            if self.experiments and self.failed_experiments == self.experiments:
                raise TooManyFailures(f"all {self.experiments} experiments failed; first error in evaluations.jsonl, "
                                      "last: see results.json")
        except TooManyFailures as exc:
            status, error = "stopped", str(exc)
        except PgrcError as exc:  # a plugin broke its contract, or the journal failed: record what was done, then say it
            status, error, fault = "failed", str(exc), exc
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user"
        finally:
            self.evaluator.close()
        with interrupt.final_write():  # a first signal now lets the write finish
            res = results.assemble(self, finals, status, error, time.perf_counter() - t0)
            res["start"] = self.start  # where learning started (pgrc/learning/start.py)
            try:
                self.emit("close", res)  # results.json is written whatever happened (and space allows)
                write_best_params(self.run_dir, res)
            except (SinkError, OSError) as exc:
                what = str(exc) if isinstance(exc, SinkError) else f"best_params.yaml: {one_line(exc)}"
                fault = fault or SinkError(f"{what}; {error or 'the run had ended'}")
        if status == "interrupted":
            raise KeyboardInterrupt
        if fault is not None:
            raise fault
        if res["status"] != "ok":  # results.assemble also fails a run with a strategy none of whose experiments ran
            raise TooManyFailures(res["error"])
        return res

    def _run_layer(self, sessions: list[Session]) -> None:
        if self.cfg.selection.handover:
            self._handover(sessions)
        # Iteration 0: the start point's center evaluation (the "before" of the learning curve).
        for s, rec in zip(sessions, self._evaluate([Request(s, s.optimizer.center, "center", 0) for s in sessions])):
            s.center_fitness = s.start_fitness = rec["fitness"]
            s.consider(s.optimizer.center, rec["fitness"])
            s.unselected.append((np.array(s.optimizer.center, float), [float(e["fitness"]) for e in rec["experiments"]]))
            if not s.mask.any():
                s.stop_reason = "nothing to learn at this layer"
        self._exact([s for s in sessions if s.running])
        while True:
            stepping = [s for s in sessions if s.running and self._can_iterate(s)]
            if not stepping:
                break
            steps = self._iterate(stepping)
            self.adopted = {}
            clusters = self._contiguity(stepping) if self.contiguity is not None else {}
            for s in stepping:
                self.emit("iteration", self._iteration_record(s, steps[s.plan.id], clusters.get(s.plan.id, [])))
            self._exact(stepping)
        if self.cfg.selection.rule == "recommendation":
            self._recommend([s for s in sessions if s.mask.any()])
        else:
            self._race([s for s in sessions if s.mask.any()])

    @staticmethod
    def _recommend(sessions: list[Session]) -> None:
        """``selection.rule=recommendation``: each session returns its optimizer's ``recommendation()``
        (pycma's mean, Nevergrad's ``recommend()``, Optuna's best trial, PG's average of its last
        centers), no evaluation spent on choosing; its learning-time estimate is the noisy fitness of
        that point where it was evaluated as a candidate (else none)."""
        for s in sessions:
            x = np.clip(np.asarray(s.optimizer.recommendation(), float), 0.0, 1.0)
            seen = [f for f, y in s.seen if np.allclose(x, y, atol=1e-12)]
            s.result_x, s.result_fitness = x, (max(seen) if seen else float("nan"))

    def _exact(self, sessions: list[Session]) -> None:
        """Exact relevance (``pgrc.learning.exact``): exclude what no experiment read, include what was read
        since; then, under common random numbers, the rounds of inert probes at each center."""
        todo = [s for s in sessions if s.exact is not None]
        for s in todo:
            self._apply(s, *s.exact.unread_changes())
        while True:
            probes = []
            for s in todo:
                ref = s.center_ref
                if ref is None or not np.array_equal(ref[0], s.optimizer.center):
                    continue  # the center moved (contiguity) since its evaluation: probe at the next one
                room = s.budget - s.reserve - s.used - s.optimizer.batch_size() - int(bool(s.optimizer.evaluates_center))
                probes += [(s, p) for p in s.exact.plan(ref[0], s.optimizer.eps, s.optimizer.active, s.iteration, room)]
            if not probes:
                break
            recs = self._evaluate([Request(s, p.x, "probe", k, seed_iteration=s.center_ref[1])
                                   for k, (s, p) in enumerate(probes)])
            for (s, p), rec in zip(probes, recs):
                self._apply(s, *s.exact.result(p, exact.same_outcomes(rec["experiments"], s.center_ref[2])))

    def _apply(self, s: Session, out: list[int], back: list[int]) -> None:
        """Tell the optimizer what exact relevance found, and the run."""
        if out:
            s.optimizer.exclude(out)
            s.frozen += [self.space.names[j] for j in out]
            why = ", ".join(sorted({s.exact.frozen[j] for j in out}))
            self.emit("message", f"{s.plan.id}: froze {', '.join(self.space.names[j] for j in out)} ({why})")
        if back:
            s.optimizer.include(back)
            self.emit("message", f"{s.plan.id}: re-admitted {', '.join(self.space.names[j] for j in back)} "
                                  "(read, or in effect again)")

    def _can_iterate(self, s: Session) -> bool:
        reason = s.optimizer.stop_reason
        if reason:
            s.stop_reason = reason
            return False
        batch = s.optimizer.batch_size()
        if batch == 0:
            s.stop_reason = "the optimizer asked for nothing more"
            return False
        need = batch + int(bool(s.optimizer.evaluates_center))
        if s.used + need > s.budget - s.reserve:
            s.stop_reason = "budget spent"
            return False
        return True

    def _iterate(self, sessions: list[Session]) -> dict[str, Any]:
        asked = {s.plan.id: s.ask(len(self.space), self.plan.optimizer_name) for s in sessions}
        for s in sessions:
            s.iteration += 1
        records = self._evaluate([Request(s, x, "policy", k) for s in sessions for k, x in enumerate(asked[s.plan.id])])
        steps, pos = {}, 0
        for s in sessions:
            n = len(asked[s.plan.id])
            batch = records[pos : pos + n]
            steps[s.plan.id] = s.tell(self.plan.optimizer_name, asked[s.plan.id], [r["fitness"] for r in batch])
            pos += n
            for j in steps[s.plan.id].newly_frozen:
                s.frozen.append(self.space.names[j])
            if not s.optimizer.evaluates_center:
                for x, r in zip(asked[s.plan.id], batch):  # its evaluated points are its candidates
                    s.consider(x, r["fitness"])
                # no center is evaluated: the learning curve shows the best of the iteration's points
                s.center_fitness = max((r["fitness"] for r in batch), default=s.center_fitness)
        centered = [s for s in sessions if s.optimizer.evaluates_center]
        centers = [np.array(s.optimizer.center, float) for s in centered]
        recs = self._evaluate([Request(s, x, "center", 0) for s, x in zip(centered, centers)])
        for s, x, rec in zip(centered, centers, recs):
            s.center_fitness = rec["fitness"]
            s.consider(x, rec["fitness"])
            s.tell(self.plan.optimizer_name, [x], [rec["fitness"]], "center")  # the optimizer asked for it: it is told
        return steps

    def _contiguity(self, sessions: list[Session]) -> dict[str, list[str]]:
        clusters, points = contiguity.trials(sessions, self.contiguity)
        self.adopted = {}
        if points:
            recs = self._evaluate([Request(v, x, "contiguity", k) for v, x, k, _ in points])
            for v, xs, fs, sources in contiguity.by_session(points, [r["fitness"] for r in recs]):
                for x, f in zip(xs, fs):
                    v.consider(x, f)
                step = v.tell(self.plan.optimizer_name, xs, fs, "foreign")  # it goes on from the best beating its center
                if step.adopted is not None:
                    v.center_fitness = fs[step.adopted]
                    self.adopted[v.plan.id] = sources[step.adopted]
        return clusters

    def _iteration_record(self, s: Session, step: Any, cluster: list[str]) -> dict[str, Any]:
        names = [n for n, m in zip(self.space.names, s.mask) if m]
        idx = [self.space.index(n) for n in names]
        raw = self.space.to_raw(s.optimizer.center)
        active = step.active if step.active is not None else s.optimizer.active

        def column(values: Any) -> Any:
            if values is None:
                return None
            return {n: (None if math.isnan(values[i]) else float(values[i])) for n, i in zip(names, idx)}

        return IterationRecord(
            layer=s.plan.layer, session=s.plan.id, strategies=list(s.plan.strategies), iteration=s.iteration,
            center={n: float(raw[i]) for n, i in zip(names, idx)}, center_fitness=s.center_fitness,
            gradient=column(step.gradient), relevance=column(step.relevance),
            active=[n for n, i in zip(names, idx) if active[i]], frozen=list(s.frozen), cluster=cluster,
            adopted=self.adopted.get(s.plan.id), evaluations_used=s.used, budget=s.budget,
            info=dict(step.info),
        ).to_dict()

    def _run_info(self) -> RunInfo:
        layers = []
        for lp in self.layers:
            layers.append({
                "layer": lp.layer,
                "terms": self.layer_terms[lp.layer],
                "sessions": [{"id": p.id, "strategies": p.strategies, "prefix": list(p.prefix), "groups": p.learn_groups,
                              "budget": self.plan.budgets[p.id]} for p in lp.sessions],
            })
        params = {n: {"low": float(lo), "high": float(hi), "init": float(i)}
                  for n, lo, hi, i in zip(self.space.names, self.space.low, self.space.high, self.space.init)}
        return RunInfo(self.run_dir, self.plan.optimizer_name, self.cfg.seed, self.scenario, self.strategies,
                       layers, params, getattr(self.plan.optimizer_options, "relevance_threshold", None))


def _sink_name(sink: Sink) -> str:
    return f"sink {type(sink).__name__}"
