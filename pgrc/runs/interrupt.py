"""Stopping a run cleanly: SIGINT and SIGTERM, deferred while a record is being written.

The first SIGINT (Ctrl-C) or SIGTERM raises ``KeyboardInterrupt`` in the main thread, so the
learner stops, writes ``results.json`` with status ``interrupted`` and the plot, and exits. While
the learner turns finished experiments into journal records (``deferred()``), the signal waits
until the section ends: the journal and the counts in ``results.json`` never differ by one.
A second signal exits at once (``os._exit``) after stopping the worker processes: the journal,
written a whole line at a time, stays consistent and the run can be resumed (docs/resume.md).

Worker processes are stopped (``stop_workers``) rather than waited for: a running experiment is
lost, never half-recorded, and the resume runs it again.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
from typing import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.signum: int | None = None  # the first signal received
        self.reason = ""  # "signal" | "waiting" (a manual run that stopped to wait for answers)
        self.pending = False  # a signal arrived inside a deferred section
        self.depth = 0  # deferred sections entered
        self.quiet = False  # inside the final write: a first signal is noted, not raised


STATE = _State()


def received() -> bool:
    """True once the run was asked to stop (a signal, or a manual run that stopped to wait)."""
    return STATE.signum is not None or bool(STATE.reason)


def exit_code() -> int:
    """128 + the signal number (130 for SIGINT, 143 for SIGTERM); 75 for a run waiting for answers."""
    if STATE.reason == "waiting":
        return 75  # EX_TEMPFAIL: try again later (pgrc-resume)
    return 128 + (STATE.signum or signal.SIGINT)


def stop(reason: str) -> None:
    """Stop the run from inside (e.g. the manual evaluator gave up waiting): KeyboardInterrupt."""
    STATE.reason = reason
    raise KeyboardInterrupt(reason)


def stop_workers(timeout: float = 1.0) -> None:
    """Terminate this process's child processes (evaluator workers), then kill what is left."""
    children = mp.active_children()
    for p in children:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in children:
        with contextlib.suppress(Exception):
            p.join(timeout / max(len(children), 1))
            if p.is_alive():
                p.kill()


def _handler(signum: int, frame: object) -> None:
    name = signal.Signals(signum).name
    if STATE.signum is not None:  # the second one: leave now
        print(f"pgrc: second {name}: exiting at once; the journal is consistent, continue with pgrc-resume",
              file=sys.stderr, flush=True)
        stop_workers(0.5)
        os._exit(exit_code())
    STATE.signum = signum
    if STATE.quiet:
        print(f"pgrc: {name} while writing the results: finishing the write", file=sys.stderr, flush=True)
        return
    print(f"pgrc: {name}: stopping; results.json will say 'interrupted' (again to exit at once)",
          file=sys.stderr, flush=True)
    if STATE.depth > 0:
        STATE.pending = True
        return
    raise KeyboardInterrupt(name)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A section a first signal does not cut: it is raised when the section ends."""
    STATE.depth += 1
    try:
        yield
    finally:
        STATE.depth -= 1
    if STATE.depth == 0 and STATE.pending:
        STATE.pending = False
        raise KeyboardInterrupt(signal.Signals(STATE.signum or signal.SIGINT).name)


@contextlib.contextmanager
def final_write() -> Iterator[None]:
    """Writing the results: a first signal is noted and the write finishes; a second exits."""
    STATE.quiet = True
    try:
        yield
    finally:
        STATE.quiet = False


@contextlib.contextmanager
def handlers() -> Iterator[None]:
    """Install the SIGINT/SIGTERM handlers for the duration of a run (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    STATE.reset()
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in previous.items():
            with contextlib.suppress(Exception):
                signal.signal(s, h)
