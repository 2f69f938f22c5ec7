"""The progress display, for people and for logs.

In a terminal (rich): an overall bar of the run's evaluations with its ETA, one bar per session
with its evaluations and best fitness, then a summary table of the strategies.

When stderr is not a terminal (a log file, CI, a batch job): one plain line every
``PGRC_PROGRESS_EVERY`` seconds (default 30) with the evaluations done, the best fitness so far
and the ETA; messages as plain lines; and a final summary in plain lines that wrap instead of
being cut at the log's width.

The ETA extrapolates the pace of this process's evaluations since the replay of a resumed run ended
(``replayed``: the evaluations its journal held) to the evaluations still in the budgets; sessions
that stop early (every parameter frozen) make it an upper bound.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import textwrap
import threading
import time
from dataclasses import dataclass
from typing import Any, Iterator, Optional

from pgrc.errors import ConfigError
from pgrc.options import check_fields, option
from pgrc.runs.sinks import RunInfo, Sink

DEFAULT_EVERY = 30.0
#: seconds between plain lines: one a second at most (0 or less would print without pause), one a day at least
EVERY_BOUNDS = (1.0, 86400.0)


def every_from_env(environ: Any = None) -> float:
    """``PGRC_PROGRESS_EVERY`` in seconds (``DEFAULT_EVERY`` when unset or empty); a value that is
    not a number in ``EVERY_BOUNDS`` is a ``ConfigError`` in one line naming the variable."""
    text = (os.environ if environ is None else environ).get("PGRC_PROGRESS_EVERY")
    if text is None or not text.strip():
        return DEFAULT_EVERY
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    low, high = EVERY_BOUNDS
    if not low <= value <= high:  # nan and ±inf too
        raise ConfigError(f"PGRC_PROGRESS_EVERY={text!r} is invalid; valid: seconds between progress lines, a number "
                          f"in [{low:g}, {high:g}] (unset: {DEFAULT_EVERY:g})")
    return value
_LIVE: list[Any] = []  # the live terminal displays of this process (paused while a prompt waits)


@contextlib.contextmanager
def paused() -> Iterator[None]:
    """Stop the live bars while something reads the terminal (the manual evaluator's prompt)."""
    live = [p for p in _LIVE if p.live.is_started]
    for p in live:
        p.stop()
    try:
        yield
    finally:
        for p in live:
            p.start()


def _clock(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return "–"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class ProgressSink(Sink):
    """The progress display on stderr (bars in a terminal, a plain line now and then elsewhere) and the summary.

    :param enabled: False shows nothing but warnings (a sink dropped, a failure).
    :param every: seconds between plain lines when not in a terminal (``PGRC_PROGRESS_EVERY``).
    :param terminal: force the terminal (True) or the plain-line (False) display.
    :param replayed: evaluations a resumed run replays from its journal (left out of the pace)."""

    @dataclass
    class Options:
        enabled: bool = option(True, "show the display (the run's progress=false: warnings only)")
        every: Optional[float] = option(None, "seconds between plain lines when stderr is not a terminal",
                                        low=EVERY_BOUNDS[0], high=EVERY_BOUNDS[1],
                                        none=f"PGRC_PROGRESS_EVERY, else {DEFAULT_EVERY:g}")

        def __post_init__(self) -> None:
            check_fields(self, "sink_options.progress")
            if self.every is None:
                every_from_env()  # checked before the run directory exists

    @classmethod
    def from_run(cls, state: Any) -> dict[str, Any]:
        """A resumed run's replayed evaluations, left out of the pace."""
        return {"replayed": state.evaluations} if state.resume else {}

    def __init__(self, run_dir: Any = None, enabled: bool = True, every: float | None = None,
                 terminal: bool | None = None, replayed: int = 0) -> None:
        from rich.console import Console

        self.enabled = enabled
        self.console = Console(stderr=True)
        self.terminal = self.console.is_terminal if terminal is None else terminal
        self.out = Console(file=sys.stdout, width=None if sys.stdout.isatty() else 110)
        self.every = float(every) if every is not None else every_from_env()
        self.progress = None
        self.tasks: dict[str, Any] = {}
        self.overall = None
        self.best: dict[str, float] = {}
        self.layer = 0  # the layer of the latest evaluation
        self.names: dict[str, str] = {}  # session -> its strategies
        self.budgets: dict[str, int] = {}
        self.total = 0
        self.done = 0
        self.run_dir = None
        self._t0 = time.monotonic()
        self.replayed = int(replayed)
        self._pace_from: float | None = None  # when the evaluations counted in the pace began
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    # -- lifecycle -----------------------------------------------------------------------------

    def open(self, info: RunInfo) -> None:
        self.run_dir = info.run_dir
        for layer in info.layers:
            for s in layer["sessions"]:
                self.budgets[s["id"]] = s.get("budget", 0)
        self.total = sum(self.budgets.values())
        self._chains = {s["id"]: "·".join(s["prefix"]) for l in info.layers for s in l["sessions"]}
        self._t0 = time.monotonic()
        self._pace_from = self._t0 if self.replayed == 0 else None
        if not self.enabled:
            return
        if self.terminal:
            self.console.print(f"pgrc: {info.algorithm}, seed {info.seed}, {len(self.budgets)} sessions, at most "
                               f"{self.total} evaluations; run directory {self.run_dir}", soft_wrap=True, highlight=False)
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
            )

            self.progress = Progress(
                TextColumn("[bold]{task.fields[session]}[/] {task.fields[chain]}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("best {task.fields[best]}"),
                TimeElapsedColumn(),
                TextColumn("{task.fields[eta]}"),
                console=self.console,
                transient=False,
            )
            self.progress.start()
            _LIVE.append(self.progress)
            self.overall = self.progress.add_task("", total=self.total or None, session="run", chain="all sessions",
                                                  best="–", eta="ETA –")
        else:
            self._line(f"pgrc: {info.algorithm}, seed {info.seed}, {len(self.budgets)} sessions, at most "
                       f"{self.total} evaluations; run directory {self.run_dir}")
            self._thread = threading.Thread(target=self._ticker, name="pgrc-progress", daemon=True)
            self._thread.start()

    def evaluation(self, record: dict[str, Any], traces: list) -> None:
        if record.get("role") == "final":
            return
        sid = record.get("session")
        f = record.get("fitness")
        with self._lock:
            self.done += 1
            if self.done == self.replayed:
                self._pace_from = time.monotonic()
            self.layer = int(record.get("layer") or 0)
            self.names[sid] = ",".join(record.get("strategies") or [])
            if f is not None and math.isfinite(f):
                self.best[sid] = max(self.best.get(sid, -math.inf), f)
        if self.progress is None:
            return
        if sid not in self.tasks:
            self.tasks[sid] = self.progress.add_task(
                "", total=self.budgets.get(sid) or None, session=sid, chain=self._chains.get(sid, ""), best="–", eta="")
        self.progress.update(self.tasks[sid], advance=1, best=f"{self.best.get(sid, float('nan')):.4f}")
        best = max(self.best.values(), default=float("nan"))
        self.progress.update(self.overall, completed=self.done, best=f"{best:.4f}", eta=f"ETA {_clock(self.eta())}")

    def message(self, text: str) -> None:
        if not self.enabled:
            if "failed" in text or "dropped" in text:
                self._line(f"pgrc: {text}")
            return
        if self.progress is not None:
            self.progress.console.print(text, soft_wrap=True)
        else:
            self._line(text)

    def close(self, results: dict[str, Any]) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if not self.enabled:
            return
        if self.progress is not None:
            for sid, task in self.tasks.items():  # sessions that stopped early: show where they stopped
                self.progress.update(task, total=self.progress.tasks[task].completed)
            self.progress.update(self.overall, total=self.done, completed=self.done, eta="")
            self.progress.stop()
            if self.progress in _LIVE:
                _LIVE.remove(self.progress)
            self._table(results)
        else:
            self._plain_summary(results)

    # -- helpers -------------------------------------------------------------------------------

    def eta(self) -> float | None:
        """Seconds left at the pace of the evaluations run in this process."""
        with self._lock:
            fresh, left, start = self.done - self.replayed, max(self.total - self.done, 0), self._pace_from
        if start is None or fresh < 1:
            return None
        return (time.monotonic() - start) / fresh * left

    def status_line(self) -> str:
        with self._lock:
            done, total, layer = self.done, self.total, self.layer
            here = {sid: f for sid, f in self.best.items() if sid.startswith(f"L{layer}.")}
        share = f" ({100 * done / total:.0f}%)" if total else ""
        if here:
            sid = max(here, key=here.get)
            best_s = f"layer {layer} best {here[sid]:.4f} ({self.names.get(sid) or sid})"
        else:
            best_s = "best –"
        return (f"pgrc: {done}/{total} evaluations{share}, {best_s}, elapsed "
                f"{_clock(time.monotonic() - self._t0)}, ETA {_clock(self.eta())}")

    def _ticker(self) -> None:
        while not self._stop.wait(self.every):
            self._line(self.status_line())

    def _line(self, text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    def _table(self, results: dict[str, Any]) -> None:
        from rich.table import Table

        from pgrc.commands.tables import print_whole

        from rich import box

        table = Table(title=f"pgrc · {results['algorithm']} · seed {results['seed']} · {results['scenario']}",
                      box=box.SIMPLE_HEAD, caption_justify="left", pad_edge=False, collapse_padding=True)
        optima = _optima(results)
        optimum = len(set(optima.values())) > 1  # one known optimum for all: the verdict line says it
        chains = [[b if i == 0 else f"› {b}" for i, b in enumerate(s["behaviors"])] for s in results["strategies"].values()]
        table.add_column("strategy", no_wrap=True)
        table.add_column("behaviors", no_wrap=True)  # one a line
        for col in ("start", "result", "gain", "while\nlearning", *(["known\noptimum"] if optimum else [])):
            table.add_column(col, no_wrap=True, justify="right")
        table.caption = ("result: re-evaluated on fresh seeds (mean ± std); start: the start on the same seeds; "
                         "gain: result − start; while learning: the best fitness seen while learning")
        best = results["best"]["strategy"]
        for (name, s), chain in zip(results["strategies"].items(), chains):
            re = s.get("reevaluation")
            fit = f"{re['fitness']:.3f} ± {re['std']:.3f}" if re else "–"
            lf = s.get("learning_fitness")
            table.add_row(("★ " if name == best else "") + name, "\n".join(chain), _num(s.get("start_fitness"), 3),
                          fit, _gain(s, 3), _num(lf, 3), *([_num(optima.get(name), 3)] if optimum else []))
        print_whole(self.out, table)
        if verdict(results):
            self.out.print(verdict(results), soft_wrap=True, markup=False)
        if results.get("status") != "ok":
            self.out.print(f"[red]{results.get('status')}:[/] {results.get('error')}", soft_wrap=True)
        self.out.print(f"{results['evaluations']} evaluations, {results['experiments']} experiments, "
                       f"{results['wall_time']:.1f} s")
        if _costs(results):
            self.out.print(_costs(results), soft_wrap=True)
        self.out.print(f"run directory: {self.run_dir}", soft_wrap=True)

    def _plain_summary(self, results: dict[str, Any]) -> None:
        """The summary as plain lines for a log: wrapped at 100 columns, continuation indented."""
        out = sys.stdout
        wrap = lambda text: textwrap.fill(text, width=100, subsequent_indent="    ", break_on_hyphens=False)  # noqa: E731
        print(wrap(f"pgrc · {results['algorithm']} · seed {results['seed']} · {results['scenario']} · "
                   f"status {results.get('status')}"), file=out)
        best = results["best"]["strategy"]
        for name, s in results["strategies"].items():
            re = s.get("reevaluation")
            fit = f"{re['fitness']:.4f} ± {re['std']:.4f} on fresh seeds" if re else "not re-evaluated"
            lf = s.get("learning_fitness")
            lf_s = f"{lf:.4f}" if lf is not None else "–"
            start = f"start {_num(s.get('start_fitness'))}, gain {_gain(s)}, " if s.get("start_fitness") is not None else ""
            print(wrap(f"{'*' if name == best else ' '} {name}: {' > '.join(s['behaviors'])}: fitness {fit}, "
                       f"{start}best while learning {lf_s}, {s['evaluations']} evaluations"), file=out)
        if verdict(results):
            print(wrap(verdict(results)), file=out)
        if results.get("status") != "ok":
            print(wrap(f"{results.get('status')}: {results.get('error')}"), file=out)
        print(f"{results['evaluations']} evaluations, {results['experiments']} experiments, "
              f"{results['wall_time']:.1f} s", file=out)
        if _costs(results):
            print(wrap(_costs(results)), file=out)
        print(f"run directory: {self.run_dir}", file=out, flush=True)


def _num(value: float | None, digits: int = 4) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _relative(s: dict[str, Any]) -> float | None:
    """A strategy's gain over its start as a share of the start's fitness (None: not measured)."""
    gain, start = s.get("gain"), s.get("start_fitness")
    if gain is None or start is None or not abs(start) > 1e-12:
        return None
    return gain / abs(start)


def _gain(s: dict[str, Any], digits: int = 4) -> str:
    """``+0.2341 (+12 %)``: the result's fresh-seed fitness minus the start's, on the same seeds."""
    gain, rel = s.get("gain"), _relative(s)
    if gain is None:
        return "–"
    return f"{gain:+.{digits}f}" + (f" ({100 * rel:+.0f} %)" if rel is not None else "")


def _optima(results: dict[str, Any]) -> dict[str, float]:
    """Each strategy's known optimum fitness (a world with a known optimum: ``ground_truth``)."""
    truth = (results.get("ground_truth") or {}).get("strategies") or {}
    return {name: float(t["fitness"]) for name, t in truth.items() if isinstance(t, dict) and t.get("fitness") is not None}


def verdict(results: dict[str, Any]) -> str:
    """One line below the final table: which strategy is best and by how much it beats the next,
    how much learning gained over the start (the median over the strategies of their relative
    gains), and, for a world with a known optimum, how close the best came to it. "" when no
    strategy was re-evaluated."""
    fitness = {n: s["reevaluation"]["fitness"] for n, s in results.get("strategies", {}).items()
               if s.get("reevaluation") and s["reevaluation"].get("fitness") is not None}
    best = results.get("best", {}).get("strategy")
    if best not in fitness:
        return ""
    others = sorted(((f, n) for n, f in fitness.items() if n != best), reverse=True)
    line = f"{best} is best: {fitness[best]:.3f}" + (f" ({fitness[best] - others[0][0]:+.3f} over {others[0][1]})"
                                                     if others else " (the only strategy)")
    rel = sorted(r for s in results["strategies"].values() if (r := _relative(s)) is not None)
    if rel:
        median = rel[len(rel) // 2] if len(rel) % 2 else (rel[len(rel) // 2 - 1] + rel[len(rel) // 2]) / 2
        line += (f"; learning gained {100 * median:+.0f} % over the start (median of {len(rel)})" if len(rel) > 1 else
                 f"; learning gained {100 * median:+.0f} % over the start")
    optimum = _optima(results).get(best)
    if optimum:
        line += f"; the known optimum is {optimum:.3f}: {best} reaches {100 * fitness[best] / optimum:.0f} % of it"
    return line


def _costs(results: dict[str, Any]) -> str:
    """What of the run's evaluations went to the end-of-session races and the inert probes ("" if none)."""
    race, probes = results.get("race") or {}, results.get("probes") or 0
    parts = []
    if race.get("evaluations") or race.get("reused"):
        parts.append(f"of which the races {race['evaluations']} evaluations ({race['experiments']} experiments)"
                     + (f", and they reused {race['reused']} earlier ones" if race.get("reused") else ""))
    if probes:
        parts.append(f"{'and ' if parts else 'of which '}the inert probes {probes} evaluations")
    return "; ".join(parts)
