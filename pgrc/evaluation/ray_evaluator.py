"""``evaluator=ray``: experiments on Ray actors, on this machine or on a Ray cluster.

Each actor builds an ``ExperimentRunner`` (plugins, scenario, world) once and keeps it between
experiments and batches; the evaluator keeps one experiment in flight per actor, so it knows which
experiment each actor runs. An actor that dies (its process killed, its node gone) loses only
that experiment, which runs again on another actor, up to ``retries`` times; a replacement actor
is started wherever the cluster has room. A time-out kills the actor (``ray.kill``) and retries
the experiment once. Results are those of ``evaluator=serial`` for the same seed (every job
carries its own seed). See docs/cluster.md.

Ray is an optional dependency: ``pip install -e ".[ray]"``.
"""

from __future__ import annotations

import collections
import logging
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from pgrc.errors import ConfigError, PgrcError
from pgrc.evaluation.evaluators import (
    EvaluatorError,
    TimeLimits,
    _Tracker,
    build_options,
    timeout_option,
)
from pgrc.evaluation.experiment import ExperimentRunner, Job, Outcome, RunnerSpec
from pgrc.evaluation.workers import WORKER_ENV
from pgrc.options import check_fields, option


class _RayWorker:
    """The actor: one ``ExperimentRunner`` for its whole life."""

    def __init__(self, spec: RunnerSpec, paths: list[str]) -> None:
        os.environ[WORKER_ENV] = "ray"
        for p in paths:  # the driver's extra import paths that exist here (plugin folders)
            if p not in sys.path and os.path.isdir(p):
                sys.path.append(p)
        self.runner = ExperimentRunner(spec)

    def ready(self) -> tuple[int, str]:
        import ray

        return os.getpid(), ray.get_runtime_context().get_node_id()

    def run(self, job: Job) -> Outcome:
        return self.runner.run(job)


class _Actor:
    def __init__(self, handle: Any, ready_ref: Any) -> None:
        self.handle = handle
        self.ready_ref = ready_ref  # ready() while starting
        self.state = "starting"  # starting | idle | busy | dead
        self.inflight: collections.deque[tuple[Any, int, float | None]] = collections.deque()  # run() calls
        self.started = 0.0  # when the first call in flight started (an actor runs its calls in order)
        self.pid: int | None = None
        self.node: str | None = None

    @property
    def job(self) -> int | None:
        return self.inflight[0][1] if self.inflight else None

    @property
    def limit(self) -> float | None:
        return self.inflight[0][2] if self.inflight else None

    def refs(self) -> list[Any]:
        return [self.ready_ref] if self.state == "starting" else [r for r, _, _ in self.inflight]

    def finished(self, ref: Any) -> int:
        k = next(n for n, (r, _, _) in enumerate(self.inflight) if r == ref)
        _, i, _ = self.inflight[k]
        del self.inflight[k]
        if k == 0:
            self.started = time.monotonic()
        if not self.inflight:
            self.state = "idle"
        return i

    def unsent(self) -> list[int]:
        return [i for _, i, _ in list(self.inflight)[1:]]


class RayEvaluator:
    """Runs experiments on Ray actors, each keeping its built world between experiments."""

    name = "ray"

    @dataclass
    class Options:
        address: str = option("local", "local: a private Ray instance here; auto: the cluster `ray start` made; "
                              "host:port or ray://host:10001", valid="give local, auto, host:port or ray://host:port")
        num_cpus: Optional[int] = option(None, "CPUs of the private local instance", low=1, integer=True,
                                         none="all of this machine")
        workers: Optional[int] = option(None, "actors", low=1, integer=True, none="one actor per CPU: the "
                                        "cluster's CPUs / cpus_per_worker")
        cpus_per_worker: float = option(1.0, "Ray CPUs each actor reserves, a finite number (e.g. 1, or 0.5 for two "
                                        "actors per CPU; Ray counts in steps of 0.0001)", low=1e-4, high=1e6,
                                        high_open=True)
        timeout_s: Optional[float] = timeout_option()
        retries: int = option(2, "re-runs of an experiment whose actor died (its process, its node)", low=0,
                              integer=True)
        start_timeout_s: float = option(300.0, "give up when no actor is up for this long (a cluster with no room); "
                                        "finite seconds, it bounds connecting to the cluster, then starting an "
                                        "actor", low=0, high=1e7, low_open=True, high_open=True)

        def __post_init__(self) -> None:
            check_fields(self, "evaluator")  # each field against its bounds (option metadata)
            # across fields, in code: a cluster has the CPUs its nodes were started with
            if self.num_cpus is not None and self.address != "local":
                raise ConfigError(f"evaluator.num_cpus={self.num_cpus} applies only to evaluator.address=local; "
                                  f"a cluster ({self.address}) has the CPUs its nodes were started with")
            _endpoint(self.address)  # host:port and ray://host:port must parse

    MAX_START_FAILURES = 3
    # run() calls in flight per actor. 1: an actor that dies takes at most its running call with it.
    # With a second call queued behind it, a dying actor can also drop the reply of the call it had
    # just finished (measured: 1 run in 10 of tests/test_evaluators.py's suicidal kick under load),
    # so a death could re-run, and blame, an experiment that did nothing wrong.
    DEPTH = 1

    @classmethod
    def preflight(cls, options: dict[str, Any]) -> None:
        """Before anything is written (``pgrc.learning.planning``): a cluster address must answer a TCP
        connection within ``start_timeout_s`` (Ray itself retries an unreachable one for minutes)."""
        o = options if isinstance(options, cls.Options) else build_options(cls, dict(options))
        where = _endpoint(o.address)
        if where is not None:
            _reachable(o.address, *where, o.start_timeout_s)

    def __init__(self, spec: RunnerSpec, registry=None, **options: Any) -> None:
        self.options = o = build_options(type(self), options)
        self.preflight(o)
        try:
            import ray
        except ImportError:
            raise ConfigError('evaluator=ray needs Ray: pip install -e ".[ray]" (or pip install "ray>=2.9"), '
                              "or use evaluator=process") from None
        self.ray = ray
        self.spec = spec
        self._registry = registry
        self._bound_runner: ExperimentRunner | None = None
        self._owns = False
        if not ray.is_initialized():
            kw: dict[str, Any] = dict(include_dashboard=False, logging_level=logging.WARNING, log_to_driver=True)
            if o.address == "local":
                kw["num_cpus"] = o.num_cpus
            # Ray puts the driver's working directory first on every worker's sys.path unless the job
            # has a working_dir of its own: give it an empty one, so that a ./pgrc/ (or any module) in
            # the directory pgrc was started from is never imported by an actor.
            with tempfile.TemporaryDirectory(prefix="pgrc-ray-") as empty:
                try:
                    ray.init(address=o.address, runtime_env={"working_dir": empty}, **kw)
                except (ConnectionError, ValueError, RuntimeError, OSError) as exc:
                    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                    raise ConfigError(f"evaluator.address={o.address}: cannot connect to a Ray cluster ({first}); "
                                      "start one with `ray start --head`, or use evaluator.address=local") from None
            self._owns = True
        # else: a Ray driver or task already (Hydra's Ray launcher, a user's script): use its cluster.
        # A task blocked waiting on our actors lends its CPU to them, so this nests without deadlock.
        cpus = float(ray.cluster_resources().get("CPU", 0.0))
        self.workers = o.workers or max(1, int(cpus // o.cpus_per_worker))
        self._remote = ray.remote(num_cpus=o.cpus_per_worker, max_restarts=0, max_task_retries=0)(_RayWorker)
        self._paths = [p for p in sys.path if p and os.path.isdir(p)]
        self._actors: list[_Actor] = []
        self._start_failures = 0
        self.limits = TimeLimits(o.timeout_s, self._time_bound)
        self.stats: dict[str, int] = {"deaths": 0, "timeouts": 0}
        self.batch: _Tracker | None = None  # the batch being run (its queue, what is left)

    # -- actors ----------------------------------------------------------------------------

    def _start_actor(self) -> _Actor:
        handle = self._remote.remote(self.spec, self._paths)
        return _Actor(handle, handle.ready.remote())

    def _fill(self) -> None:
        self._actors = [a for a in self._actors if a.state != "dead"]
        while len(self._actors) < self.workers:
            self._actors.append(self._start_actor())

    def _kill(self, a: _Actor) -> None:
        a.state = "dead"
        try:
            self.ray.kill(a.handle, no_restart=True)
        except Exception:
            pass

    def _time_bound(self, chain: tuple[str, ...]) -> float | None:
        # the scenario is cheap to build here (a world builds on its first experiment)
        if self._bound_runner is None:
            self._bound_runner = ExperimentRunner(self.spec, self._registry)
        return self._bound_runner.time_bound(chain)

    @property
    def pids(self) -> list[tuple[int, str]]:
        """(pid, node id) of the actors that are up."""
        return [(a.pid, a.node) for a in self._actors if a.state in ("idle", "busy") and a.pid is not None]

    # -- a batch ---------------------------------------------------------------------------

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        ray = self.ray
        t = self.batch = _Tracker(jobs, self.spec, self.options.retries)
        last_up = time.monotonic()
        while t.left:
            self._fill()
            for depth in range(1, self.DEPTH + 1):  # the next call waits at the actor
                for a in self._actors:
                    if a.state in ("idle", "busy") and len(a.inflight) < depth and t.queue:
                        i = t.queue.popleft()
                        limit = self.limits(t.jobs[i].chain)
                        if not a.inflight:
                            a.started = time.monotonic()
                        a.inflight.append((a.handle.run.remote(t.jobs[i]), i, limit))
                        a.state = "busy"
            waiting = {r: a for a in self._actors if a.state in ("starting", "busy") for r in a.refs()}
            now = time.monotonic()
            if any(a.state in ("idle", "busy") for a in self._actors):
                last_up = now
            elif now - last_up > self.options.start_timeout_s:
                self.close()
                raise EvaluatorError(f"evaluator=ray: no actor started within evaluator.start_timeout_s="
                                     f"{self.options.start_timeout_s:g} s (cluster resources: "
                                     f"{ray.cluster_resources()}); add nodes or lower evaluator.cpus_per_worker")
            deadlines = [a.started + a.limit for a in waiting.values() if a.state == "busy" and a.limit is not None]
            timeout = max(0.0, min(deadlines) - now) if deadlines else None
            timeout = 1.0 if timeout is None else min(timeout, 1.0)
            ready, _ = ray.wait(list(waiting), num_returns=1, timeout=timeout)
            for ref in ready:
                if waiting[ref].state != "dead":
                    self._receive(waiting[ref], ref, t)
            now = time.monotonic()
            for a in self._actors:
                if a.state == "busy" and a.limit is not None and now >= a.started + a.limit:
                    i, limit, behind = a.job, a.limit, a.unsent()
                    self._kill(a)
                    a.inflight.clear()
                    self.stats["timeouts"] += 1
                    t.requeue(behind)
                    t.timed_out(i, limit, self.limits.describe(t.jobs[i].chain))
        return t.outcomes()

    def _receive(self, a: _Actor, ref: Any, t: _Tracker) -> None:
        ray = self.ray
        try:
            value = ray.get(ref)
        except ray.exceptions.RayTaskError as exc:  # the call itself raised: not a lost worker
            if isinstance(exc.cause, PgrcError):  # a plugin that breaks its contract: stop the run, one line
                self.close()
                raise exc.cause from None
            if a.state == "starting":
                self.close()
                raise EvaluatorError(f"evaluator=ray: an actor cannot build scenario '{self.spec.scenario}': "
                                     f"{_summary(exc)}") from None
            i = a.finished(ref)
            t.done(i, Outcome(t.jobs[i].seed, self.spec.failure_penalty, {}, 0.0, 0.0, "failed",
                              f"worker error: {_summary(exc)}"))
            return
        except (ray.exceptions.RayActorError, ray.exceptions.RayError) as exc:
            if isinstance(exc, ray.exceptions.RayActorError) and "creation task" in str(exc) and a.state == "starting":
                self.close()
                raise EvaluatorError(f"evaluator=ray: an actor cannot build scenario '{self.spec.scenario}': "
                                     f"{_summary(exc)}") from None
            self._died(a, exc, t)
            return
        if a.state == "starting":
            a.pid, a.node = value
            a.state = "idle"
            self._start_failures = 0
        elif a.state == "busy":
            t.done(a.finished(ref), value)

    def _died(self, a: _Actor, exc: BaseException, t: _Tracker) -> None:
        was = a.state
        self._kill(a)
        self.stats["deaths"] += 1
        if was == "starting":
            self._start_failures += 1
            if self._start_failures >= self.MAX_START_FAILURES:
                self.close()
                raise EvaluatorError(f"evaluator=ray: {self._start_failures} actors in a row died before running an "
                                     f"experiment: {_summary(exc)}")
            return
        t.worker_lost(a, f"Ray: {type(exc).__name__}")

    def close(self) -> None:
        for a in self._actors:
            if a.state != "dead":
                self._kill(a)
        self._actors = []
        if self._owns and self.ray.is_initialized():
            self.ray.shutdown()
            self._owns = False


def _endpoint(address: str) -> tuple[str, int] | None:
    """(host, port) of a cluster address; None for local and auto (no network to probe)."""
    if address in ("local", "auto"):
        return None
    client = address.startswith("ray://")
    rest = address[len("ray://"):] if client else address
    host, sep, port = rest.rpartition(":")
    if not sep:
        host, port = rest, "10001" if client else "6379"
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"evaluator.address={address!r} is invalid; give local, auto, host:port or ray://host:port")
    return host.strip("[]"), int(port)


def _reachable(address: str, host: str, port: int, timeout: float) -> None:
    """Refuse, in ``timeout`` seconds at most, an address nothing answers on (name lookup included)."""
    import socket
    import threading

    outcome: list[BaseException | None] = []

    def connect() -> None:
        try:
            socket.create_connection((host, port), timeout=timeout).close()
            outcome.append(None)
        except OSError as exc:
            outcome.append(exc)

    probe = threading.Thread(target=connect, name="pgrc-ray-probe", daemon=True)
    probe.start()
    probe.join(timeout)
    if not outcome or outcome[0] is not None:
        why = f"no answer within evaluator.start_timeout_s={timeout:g} s" if not outcome else (
            getattr(outcome[0], "strerror", None) or str(outcome[0]) or type(outcome[0]).__name__)
        raise ConfigError(f"evaluator.address={address}: cannot reach a Ray cluster at {host}:{port} ({why}); "
                          "start one with `ray start --head`, or use evaluator.address=local")


def _summary(exc: BaseException) -> str:
    text = str(exc).strip()
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else type(exc).__name__
