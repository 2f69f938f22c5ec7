"""The process pool's worker processes: what runs in a worker (``_worker_main``: build the world
once, run jobs until told to stop, exit with the parent) and the parent's handle on one worker
(``_PoolWorker``: the subprocess, its two pipes, the jobs in flight). ``ProcessEvaluator``
(pgrc/evaluation/evaluators.py) schedules the jobs, the limits and the retries over them.

Workers are plain ``python`` subprocesses talking over pipes, not ``multiprocessing``: they work the
same inside any parent and need no ``if __name__ == "__main__"`` guard.
"""

from __future__ import annotations

import collections
import os
import signal
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from typing import Any

from pgrc.errors import PgrcError
from pgrc.evaluation.experiment import ExperimentRunner, Job, Outcome, RunnerSpec

#: Set in every worker process (to "process" or "ray"): plugins and tests can tell where they run.
WORKER_ENV = "PGRC_WORKER"


def _exit_with_parent(parent: int) -> None:
    """A worker whose parent was killed (a timeout, kill -9) must not linger: watch and exit."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(0)

    threading.Thread(target=watch, name="pgrc-parent-watch", daemon=True).start()


def _send(out: Connection, message: Any) -> None:
    """A message to the parent; a parent gone (killed, kill -9) ends the worker quietly."""
    try:
        out.send(message)
    except (BrokenPipeError, ConnectionResetError):
        os._exit(0)


def _worker_main() -> None:
    """A pool worker: ``python -P -c '...' JOBS_FD OUT_FD``; builds the world once, runs jobs until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's business: it stops us
    os.environ[WORKER_ENV] = "process"
    jobs = Connection(int(sys.argv[1]), writable=False)
    out = Connection(int(sys.argv[2]), readable=False)
    _exit_with_parent(os.getppid())
    try:
        spec, path = jobs.recv()
    except (EOFError, OSError):
        return
    sys.path[:] = path
    try:
        runner = ExperimentRunner(spec)
    except BaseException as exc:
        _send(out, ("init_failed", f"{type(exc).__name__}: {exc}"))
        return
    _send(out, ("ready", os.getpid()))
    while True:
        try:
            msg = jobs.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        i, job = msg
        try:
            outcome = runner.run(job)
        except PgrcError as exc:  # a plugin that breaks its contract: the parent stops the run with this line
            _send(out, ("raise", i, exc))
            continue
        try:
            _send(out, ("done", i, outcome))
        except Exception as exc:  # an outcome that cannot be pickled: Connection.send pickles first
            _send(out, ("done", i, Outcome(job.seed, spec.failure_penalty, {}, outcome.sim_time, outcome.wall_time,
                                         "failed", f"worker error: its outcome cannot be sent back "
                                                   f"({type(exc).__name__}: {exc})")))


def _how(code: int | None) -> str:
    if code is None:
        return "no exit status"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class _PoolWorker:
    """One worker subprocess and its two pipes."""

    def __init__(self, spec: RunnerSpec) -> None:
        job_r, job_w = os.pipe()
        out_r, out_w = os.pipe()
        code = "from pgrc.evaluation.workers import _worker_main; _worker_main()"
        try:
            # -P: the working directory is not put first on the worker's sys.path, so a ./pgrc/ (or
            # any module) in the directory pgrc was started from is never imported; the worker then
            # takes the parent's sys.path, and imports what the parent would.
            self.proc = subprocess.Popen([sys.executable, "-P", "-c", code, str(job_r), str(out_w)],
                                         pass_fds=(job_r, out_w), stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            os.close(job_r)
            os.close(out_w)
        self.send = Connection(job_w, readable=False)
        self.recv = Connection(out_r, writable=False)
        self.state = "starting"  # starting | idle | busy | dead
        self.was_ready = False
        self.inflight: collections.deque[tuple[int, float | None]] = collections.deque()  # sent, in order
        self.started = 0.0  # when the first job in flight started
        try:
            self.send.send((spec, list(sys.path)))
        except OSError:
            pass  # it died at once: the pipe's EOF says so

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def job(self) -> int | None:
        """The job it is running: the first of those in flight (a worker runs them in order)."""
        return self.inflight[0][0] if self.inflight else None

    @property
    def limit(self) -> float | None:
        return self.inflight[0][1] if self.inflight else None

    def assign(self, i: int, job: Job, limit: float | None) -> None:
        if not self.inflight:
            self.started = time.monotonic()
        self.inflight.append((i, limit))
        self.state = "busy"
        try:
            self.send.send((i, job))
        except OSError:  # it died: its EOF is read next
            pass

    def finished(self) -> int:
        """The running job is done; the next one in flight starts now."""
        i, _ = self.inflight.popleft()
        self.started = time.monotonic()
        if not self.inflight:
            self.state = "idle"
        return i

    def unsent(self) -> list[int]:
        """The jobs in flight behind the running one: they never started."""
        return [i for i, _ in list(self.inflight)[1:]]

    def kill(self) -> int | None:
        self.state = "dead"
        try:
            self.proc.kill()
        except ProcessLookupError:
            pass
        return self.reap()

    def reap(self) -> int | None:
        self.state = "dead"
        try:
            code = self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        for c in (self.send, self.recv):
            try:
                c.close()
            except OSError:
                pass
        return code

    def stop(self) -> None:
        if self.state == "dead":
            return
        try:
            self.send.send(None)
        except OSError:
            pass
        try:
            self.proc.wait(timeout=3)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.reap()
