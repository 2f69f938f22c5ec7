"""Evaluators run batches of experiments: in this process, or in a pool of worker processes.

Both return outcomes in the order of the jobs, and every job carries its own seed, so results do
not depend on the evaluator, the number of workers or the order in which experiments finish.
A worker that dies marks its experiments failed ("worker died") and the pool is rebuilt.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import threading
import time
from typing import Sequence

from .errors import ConfigError, PgrcError
from .experiment import ExperimentRunner, Job, Outcome, RunnerSpec


class SerialEvaluator:
    """Runs every experiment in this process."""

    def __init__(self, spec: RunnerSpec, registry=None, workers: int = 1) -> None:
        self.runner = ExperimentRunner(spec, registry)

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        return [self.runner.run(j) for j in jobs]

    def close(self) -> None:
        pass


_WORKER: ExperimentRunner | None = None


def _init_worker(spec: RunnerSpec) -> None:
    global _WORKER
    _exit_with_parent(os.getppid())
    _WORKER = ExperimentRunner(spec)


def _exit_with_parent(parent: int) -> None:
    """A worker whose parent was killed (a timeout, Ctrl-C) must not linger: watch and exit."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, name="pgrc-parent-watch", daemon=True).start()


def _run_in_worker(job: Job) -> Outcome:
    assert _WORKER is not None
    return _WORKER.run(job)


class ProcessEvaluator:
    """Runs experiments in ``workers`` processes (spawned: safe with MuJoCo and threads)."""

    def __init__(self, spec: RunnerSpec, registry=None, workers: int = 2) -> None:
        if int(workers) < 1:
            raise ConfigError(f"evaluator.workers={workers} must be ≥ 1")
        self.spec = spec
        self.workers = int(workers)
        self._pool: cf.ProcessPoolExecutor | None = None

    def _get_pool(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(
                self.workers, mp_context=mp.get_context("spawn"), initializer=_init_worker, initargs=(self.spec,)
            )
        return self._pool

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        pool = self._get_pool()
        futures = [pool.submit(_run_in_worker, j) for j in jobs]
        out: list[Outcome] = []
        broken = False
        for job, fut in zip(jobs, futures):
            try:
                out.append(fut.result())
            except PgrcError:  # a plugin's contract broken in the worker: the run stops with its line
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
                raise
            except cf.process.BrokenProcessPool as exc:
                broken = True
                out.append(Outcome(job.seed, self.spec.failure_penalty, {}, 0.0, 0.0, "failed", f"worker died: {exc}"))
            except Exception as exc:  # e.g. an outcome that cannot be pickled
                out.append(Outcome(job.seed, self.spec.failure_penalty, {}, 0.0, 0.0, "failed",
                                   f"worker error: {type(exc).__name__}: {exc}"))
        if broken:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


EVALUATORS = {"serial": SerialEvaluator, "process": ProcessEvaluator}
