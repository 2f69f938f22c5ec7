"""Evaluators run batches of experiments: in this process, in a pool of worker processes, or on Ray.

Every evaluator returns outcomes in the order of the jobs, and every job carries its own seed, so
results do not depend on the evaluator, the number of workers, the order in which experiments
finish or how often one was retried.

Faults of the machinery, not of the experiment, are retried:

- a worker that dies (a segfault, an OOM kill, ``kill -9``) loses only the experiment it was
  running; that experiment runs again on a fresh worker, up to ``retries`` times, and is recorded
  failed ("worker died ...") only when the retries are spent;
- an experiment that runs past its wall-time limit (``timeout_s``) is killed with its worker,
  retried once, then recorded failed ("timed out ...").

Every outcome carries its retry count (``retries`` in ``evaluations.jsonl``). The default limit is
derived from the scenario's bound on simulated time (``Scenario.sim_time_bound``):
``LIMIT_FLOOR_S + WALL_PER_SIM_S`` × that bound.

The process pool starts its workers as plain ``python`` subprocesses talking over pipes, not
through ``multiprocessing``: it works the same inside any parent (a Hydra joblib/loky worker, a
submitit job, a Ray task, a daemon process) and needs no ``if __name__ == "__main__"`` guard.
"""

from __future__ import annotations

import collections
import math
import signal
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any, Callable, Optional, Sequence

from pgrc.errors import ConfigError, PgrcError
from pgrc.evaluation.experiment import ExperimentRunner, Job, Outcome, RunnerSpec
from pgrc.evaluation.workers import _how, _PoolWorker
from pgrc.options import check_fields, option

#: Default wall-time limit of one experiment: this floor (the first experiment of a worker also
#: builds its world) plus this many wall seconds per simulated second of the scenario's bound.
LIMIT_FLOOR_S = 60.0
WALL_PER_SIM_S = 10.0


class EvaluatorError(PgrcError):
    """The evaluator itself cannot go on (a worker cannot build the world, no Ray worker starts)."""


# -- options ---------------------------------------------------------------------------------


#: the bounds of ``evaluator.timeout_s``. At least 1 s: the limit is wall time, measured across a
#: worker's pipe, and a loaded machine's scheduling alone can take tenths of a second from an
#: experiment that computes for microseconds (below it every experiment would be killed). At most
#: 10⁶ s (11.6 days): the waits that enforce it take milliseconds as a C int, which ends at 24.8
#: days; a longer limit is no limit, ``inf``.
TIMEOUT_BOUNDS_S = (1.0, 1e6)


def timeout_option() -> Any:
    """``evaluator.timeout_s``, as every evaluator that enforces a wall-time limit declares it."""
    low, high = TIMEOUT_BOUNDS_S
    return option(None, "wall s per experiment", low=low, high=high, inf="no limit",
                  none="derived from the scenario")


def retries_option() -> Any:
    """``evaluator.retries``: re-runs of an experiment whose worker died."""
    return option(2, "re-runs of an experiment whose worker died", low=0, integer=True)


def build_options(cls: type, options: dict[str, Any]) -> Any:
    """``cls.Options(**options)``, an unknown key failing in one line that lists the valid ones."""
    from pgrc.options import build

    return build("evaluator", cls.Options, options)


# -- time limits -------------------------------------------------------------------------------


class TimeLimits:
    """The wall-time limit of an experiment of a chain: ``timeout_s``, or derived from the scenario.

    ``bound`` computes the scenario's simulated-time bound of a chain (``ExperimentRunner.time_bound``);
    it is only called, once per chain, when ``timeout_s`` is None.
    """

    def __init__(self, timeout_s: float | None, bound: Callable[[tuple[str, ...]], float | None]) -> None:
        self.timeout_s = timeout_s
        self._bound = bound
        self._cache: dict[tuple[str, ...], tuple[float | None, str]] = {}

    def __call__(self, chain: tuple[str, ...]) -> float | None:
        return self._get(tuple(chain))[0]

    def describe(self, chain: tuple[str, ...]) -> str:
        return self._get(tuple(chain))[1]

    def _get(self, chain: tuple[str, ...]) -> tuple[float | None, str]:
        if chain not in self._cache:
            if self.timeout_s is not None:
                limit = None if math.isinf(self.timeout_s) else float(self.timeout_s)
                self._cache[chain] = (limit, f"evaluator.timeout_s={self.timeout_s:g}")
            else:
                try:
                    b = self._bound(chain)
                except Exception:  # an unknown behavior: the experiment itself reports it
                    b = None
                if b is None or not math.isfinite(b):
                    self._cache[chain] = (None, "no limit: the scenario declares no simulated-time bound")
                else:
                    limit = LIMIT_FLOOR_S + WALL_PER_SIM_S * b
                    self._cache[chain] = (limit, f"the default evaluator.timeout_s, {LIMIT_FLOOR_S:g} s + "
                                                 f"{WALL_PER_SIM_S:g} × the scenario's {b:g} s simulated-time bound")
        return self._cache[chain]


def _failed(job: Job, spec: RunnerSpec, error: str, retries: int, wall: float = 0.0) -> Outcome:
    return Outcome(job.seed, spec.failure_penalty, {}, 0.0, wall, "failed", error, None, retries)


def _timed_out_error(limit: float, why: str, attempts: int) -> str:
    return (f"timed out: ran past its {limit:g} s wall-time limit ({why}) on {attempts} attempt(s) and was "
            "killed; raise evaluator.timeout_s if it is legitimately slow")


class _Tracker:
    """Per-job attempts of a batch: which job runs next, what happened to it, its final outcome."""

    def __init__(self, jobs: Sequence[Job], spec: RunnerSpec, retries: int) -> None:
        self.jobs, self.spec, self.retries = list(jobs), spec, retries
        self.queue = collections.deque(range(len(jobs)))
        self.results: list[Outcome | None] = [None] * len(jobs)
        self.deaths = [0] * len(jobs)
        self.timeouts = [0] * len(jobs)
        self.left = len(jobs)

    def reruns(self, i: int) -> int:
        return self.deaths[i] + self.timeouts[i]

    def done(self, i: int, outcome: Outcome) -> None:
        outcome.retries = self.reruns(i)
        if self.results[i] is None:
            self.left -= 1
        self.results[i] = outcome

    def requeue(self, indices: Sequence[int]) -> None:
        """Jobs sent to a worker that was lost before it started them: next in line, no retry counted."""
        for i in reversed(list(indices)):
            self.queue.appendleft(i)

    def lost(self, i: int, how: str) -> None:
        """Job ``i``'s worker died under it: run it again, or record it failed once retries are spent."""
        self.deaths[i] += 1
        if self.reruns(i) <= self.retries:
            self.queue.appendleft(i)
        else:
            self.done(i, _failed(self.jobs[i], self.spec,
                                 f"worker died ({how}) on each of {self.reruns(i)} attempt(s) of this experiment; "
                                 f"retries spent (evaluator.retries={self.retries})", 0))
            self.results[i].retries = self.reruns(i) - 1

    def worker_lost(self, worker: Any, how: str) -> None:
        """A worker (a pool process, a Ray actor) died with jobs in flight: the one it was running
        (``worker.job``) is lost, those queued behind it (``worker.unsent()``) never started."""
        i, behind = worker.job, worker.unsent()
        worker.inflight.clear()
        self.requeue(behind)
        self.lost(i, how)

    def timed_out(self, i: int, limit: float, why: str) -> None:
        """Job ``i`` ran past its limit and was killed: retried once, then recorded failed."""
        self.timeouts[i] += 1
        if self.timeouts[i] <= 1 and self.reruns(i) <= max(self.retries, 1):
            self.queue.appendleft(i)
        else:
            self.done(i, _failed(self.jobs[i], self.spec, _timed_out_error(limit, why, self.reruns(i)), 0, limit))
            self.results[i].retries = self.reruns(i) - 1

    def outcomes(self) -> list[Outcome]:
        assert self.left == 0
        return list(self.results)  # type: ignore[arg-type]


# -- serial ------------------------------------------------------------------------------------


class _TimedOut(BaseException):
    """Raised by SIGALRM inside an experiment: a BaseException, so the runner does not record it."""


class SerialEvaluator:
    """Runs every experiment in this process, one at a time; the wall-time limit by SIGALRM."""

    name = "serial"

    @dataclass
    class Options:
        timeout_s: Optional[float] = timeout_option()
        workers: int = option(1, "always 1: evaluator=process evaluator.workers=N runs N at once", low=1, high=1,
                              integer=True)

        def __post_init__(self) -> None:
            # first, in code: the way to more workers is another evaluator, which the bounds cannot say
            if self.workers != 1:
                raise ConfigError(f"evaluator.workers={self.workers!r} is invalid for evaluator=serial (one "
                                  f"experiment at a time); use evaluator=process evaluator.workers={self.workers}")
            check_fields(self, "evaluator")  # each field against its bounds (option metadata)

    def __init__(self, spec: RunnerSpec, registry=None, **options: Any) -> None:
        self.options = build_options(type(self), options)
        self.spec = spec
        self.runner = ExperimentRunner(spec, registry)
        self.limits = TimeLimits(self.options.timeout_s, self.runner.time_bound)
        self._alarm = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
        if not self._alarm and self.options.timeout_s is not None and not math.isinf(self.options.timeout_s):
            raise ConfigError("evaluator.timeout_s: evaluator=serial enforces it with SIGALRM, which works only in "
                              "the main thread; use evaluator=process, or evaluator.timeout_s=inf")

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        return [self._run(job) for job in jobs]

    def _run(self, job: Job) -> Outcome:
        limit = self.limits(job.chain) if self._alarm else None
        if limit is None:
            return self.runner.run(job)
        for attempt in range(2):  # a time-out is retried once
            out = self._run_limited(job, limit)
            if out is not None:
                out.retries = attempt
                return out
        return _failed(job, self.spec, _timed_out_error(limit, self.limits.describe(job.chain), 2), 1, limit)

    def _run_limited(self, job: Job, limit: float) -> Outcome | None:
        armed = [True]

        def on_alarm(signum, frame):
            if armed[0]:
                raise _TimedOut()

        previous = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, limit)
        try:
            out = self.runner.run(job)
            armed[0] = False
            return out
        except _TimedOut:
            return None
        finally:
            armed[0] = False
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)

    def close(self) -> None:
        pass


class ProcessEvaluator:
    """Runs experiments in ``workers`` worker processes, each building its world once.

    A dead worker loses only its own experiment, retried on a fresh worker; a time-out kills the
    worker running it (see the module's doc).
    """

    name = "process"

    @dataclass
    class Options:
        workers: int = option(2, "worker processes, each running one experiment at a time", low=1, integer=True)
        timeout_s: Optional[float] = timeout_option()
        retries: int = retries_option()

        def __post_init__(self) -> None:
            check_fields(self, "evaluator")  # each field against its bounds (option metadata)

    #: a worker that dies this many times in a row before it is ready: the evaluator gives up
    MAX_START_FAILURES = 3
    #: jobs in flight per worker: the running one and the next, already in its pipe
    DEPTH = 2

    def __init__(self, spec: RunnerSpec, registry=None, **options: Any) -> None:
        self.options = build_options(type(self), options)
        self.spec = spec
        self.workers = self.options.workers
        self._pool: list[_PoolWorker] = []
        self._start_failures = 0
        self._registry = registry
        self._bound_runner: ExperimentRunner | None = None
        self.limits = TimeLimits(self.options.timeout_s, self._time_bound)
        self.stats = collections.Counter()  # deaths, timeouts: for benchmarks and reports
        self.batch: _Tracker | None = None  # the batch being run (its queue, what is left)

    def _time_bound(self, chain: tuple[str, ...]) -> float | None:
        # a scenario is cheap to build (worlds build on their first experiment): ask one here
        if self._bound_runner is None:
            self._bound_runner = ExperimentRunner(self.spec, self._registry)
        return self._bound_runner.time_bound(chain)

    @property
    def pids(self) -> list[int]:
        """The process ids of the workers that are up (ready for or running an experiment)."""
        return [w.pid for w in self._pool if w.state in ("idle", "busy")]

    def _fill(self) -> None:
        self._pool = [w for w in self._pool if w.state != "dead"]
        while len(self._pool) < self.workers:
            self._pool.append(_PoolWorker(self.spec))

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        t = self.batch = _Tracker(jobs, self.spec, self.options.retries)
        while t.left:
            self._fill()
            for depth in range(1, self.DEPTH + 1):  # the next job waits in the worker's pipe
                for w in self._pool:
                    if w.state in ("idle", "busy") and len(w.inflight) < depth and t.queue:
                        i = t.queue.popleft()
                        w.assign(i, t.jobs[i], self.limits(t.jobs[i].chain))
            waiting = [w for w in self._pool if w.state in ("starting", "busy")]
            now = time.monotonic()
            deadlines = [w.started + w.limit for w in waiting if w.state == "busy" and w.limit is not None]
            timeout = max(0.0, min(deadlines) - now) if deadlines else None
            ready = set(wait([w.recv for w in waiting], timeout))
            for w in waiting:
                if w.recv in ready:
                    self._receive(w, t)
            now = time.monotonic()
            for w in self._pool:
                if w.state == "busy" and w.limit is not None and now >= w.started + w.limit:
                    i, limit, behind = w.job, w.limit, w.unsent()
                    w.kill()
                    self.stats["timeouts"] += 1
                    t.requeue(behind)
                    t.timed_out(i, limit, self.limits.describe(t.jobs[i].chain))
        return t.outcomes()

    def _receive(self, w: _PoolWorker, t: _Tracker) -> None:
        try:
            msg = w.recv.recv()
        except (EOFError, OSError):
            self._died(w, w.reap(), t)
            return
        kind = msg[0]
        if kind == "ready":
            w.state, w.was_ready = "idle", True
            self._start_failures = 0
        elif kind == "done":
            _, i, outcome = msg
            assert w.finished() == i
            t.done(i, outcome)
        elif kind == "raise":
            self.close()
            raise msg[2]
        elif kind == "init_failed":
            w.reap()
            self.close()
            raise EvaluatorError(f"evaluator=process: a worker cannot build scenario '{self.spec.scenario}': {msg[1]}")

    def _died(self, w: _PoolWorker, code: int | None, t: _Tracker) -> None:
        self.stats["deaths"] += 1
        if w.job is None:  # died before it was ready, or between jobs
            if w.was_ready:
                return
            self._start_failures += 1
            if self._start_failures >= self.MAX_START_FAILURES:
                self.close()
                raise EvaluatorError(f"evaluator=process: {self._start_failures} workers in a row died before "
                                     f"running an experiment ({_how(code)}); see their output above")
            return
        t.worker_lost(w, _how(code))

    def close(self) -> None:
        for w in self._pool:
            w.stop()
        self._pool = []
