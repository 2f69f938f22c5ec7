"""The progress display (rich): one bar per session with its evaluations and best fitness,
then a summary table of the strategies and the path of the run directory."""

from __future__ import annotations

import math
import sys
from typing import Any

from .sinks import RunInfo, Sink


class ProgressSink(Sink):
    def __init__(self, run_dir: Any = None, enabled: bool = True) -> None:
        from rich.console import Console

        self.enabled = enabled
        self.console = Console(stderr=True)
        self.out = Console(file=sys.stdout, width=None if sys.stdout.isatty() else 110)
        self.progress = None
        self.tasks: dict[str, Any] = {}
        self.best: dict[str, float] = {}
        self.budgets: dict[str, int] = {}
        self.run_dir = None

    def open(self, info: RunInfo) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.run_dir = info.run_dir
        for layer in info.layers:
            for s in layer["sessions"]:
                self.budgets[s["id"]] = s.get("budget", 0)
        if self.enabled:
            self.progress = Progress(
                TextColumn("[bold]{task.fields[session]}[/] {task.fields[chain]}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("best {task.fields[best]}"),
                TimeElapsedColumn(),
                console=self.console,
                transient=False,
            )
            self.progress.start()
        self._chains = {s["id"]: "·".join(s["prefix"]) for l in info.layers for s in l["sessions"]}

    def evaluation(self, record: dict[str, Any], traces: list) -> None:
        sid = record.get("session")
        if record.get("role") == "final" or self.progress is None:
            return
        f = record.get("fitness")
        if f is not None and math.isfinite(f):
            self.best[sid] = max(self.best.get(sid, -math.inf), f)
        if sid not in self.tasks:
            self.tasks[sid] = self.progress.add_task(
                "", total=self.budgets.get(sid) or None, session=sid, chain=self._chains.get(sid, ""), best="–"
            )
        self.progress.update(self.tasks[sid], advance=1, best=f"{self.best.get(sid, float('nan')):.4f}")

    def message(self, text: str) -> None:
        if not self.enabled:
            return
        if self.progress is not None:
            self.progress.console.print(text)
        else:
            self.console.print(text)

    def close(self, results: dict[str, Any]) -> None:
        from rich.table import Table

        if not self.enabled:
            return
        if self.progress is not None:
            for sid, task in self.tasks.items():  # sessions that stopped early: show where they stopped
                self.progress.update(task, total=self.progress.tasks[task].completed)
            self.progress.stop()
        table = Table(title=f"pgrc · {results['algorithm']} · seed {results['seed']} · {results['scenario']}")
        for col in ("strategy", "behaviors", "fitness (fresh seeds)", "best while learning", "evaluations"):
            table.add_column(col)
        best = results["best"]["strategy"]
        for name, s in results["strategies"].items():
            re = s.get("reevaluation")
            fit = f"{re['fitness']:.4f} ± {re['std']:.4f}" if re else "–"
            lf = s.get("learning_fitness")
            table.add_row(("★ " if name == best else "") + name, " › ".join(s["behaviors"]), fit,
                          f"{lf:.4f}" if lf is not None else "–", str(s["evaluations"]))
        self.out.print(table)
        if results.get("status") != "ok":
            self.out.print(f"[red]stopped:[/] {results.get('error')}")
        self.out.print(f"{results['evaluations']} evaluations, {results['experiments']} experiments, "
                       f"{results['wall_time']:.1f} s")
        self.out.print(f"run directory: {self.run_dir}")
