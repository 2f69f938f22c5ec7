"""``pgrc-compare``: compare the configurations of a Hydra multirun over their seeds.

    pgrc -m algorithm=pg,pgrc seed=0,1,2,3,4 rerun=off
    pgrc-compare multirun/2026-01-01/12-00-00

Every run directory (a job of the sweep: ``results.json``, ``evaluations.jsonl`` and
``.hydra/overrides.yaml``) belongs to the configuration given by its overrides without the
``seed=`` ones. Per configuration the table shows: the number of seeds; the final fitness
(``results.json`` ``best.fitness``, from re-evaluation on fresh seeds), mean ± std; the evaluations
the learning used (``results.json`` ``evaluations``), mean ± std; and the evaluations needed to
reach a target fitness — the number of evaluations up to and including the first ``center``
evaluation whose best-so-far fitness reaches the target (median over the seeds that reached it,
and how many did). The default target is 90 % of the best configuration's mean final fitness.
When the experiments' summaries carry a task-success flag (``--success KEY``, default ``goal``, as
the soccer world records), a column counts, per seed, the re-evaluation experiments of the best
strategy that succeeded (``results.json`` ``strategies.<best>.reevaluation.experiments[].summary``).

When the strategies in results.json carry ``optimism`` (learning fitness minus the fresh-seed
fitness of the returned point) an ``optimism`` column gives the best strategy's, mean ± std over
seeds; when they carry ``start_fitness`` (the start point's fresh-seed fitness), a column counts
the strategies whose fresh-seed fitness ended below their start's ("worse than start").

Run directories are data: a results.json that cannot be read, is not a JSON object, or lacks what
a finished run writes (``best``, ``strategies``) is skipped with one line naming it and why; a run
whose ``status`` is not ``ok`` (stopped by faults, interrupted) is left out of the statistics with
one line each (``--include-stopped`` counts it, flagged in the seeds column).

``DIR/compare.png`` gets the learning curves: best-so-far center fitness against the evaluation
index, the mean over seeds with a ±std band per configuration. A run that has stopped (budget
spent or converged) keeps its last best-so-far value to the end of the axis. Center fitness is
scored with the terms of its layer, so the curve steps up at each layer.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

PROG = "pgrc-compare"


class CompareError(Exception):
    """A user error: printed as one line."""


class BrokenRun(Exception):
    """A run directory that cannot be compared: the message says why, in one line."""


@dataclass
class Run:
    """One run directory, as far as a comparison needs it."""

    path: Path
    overrides: list[str]
    results: dict[str, Any]
    centers: list[tuple[int, float]]  # (evaluation index, center fitness), in index order
    last_index: int  # the run's last evaluation index (-1: none)
    bad_journal_lines: int = 0  # evaluations.jsonl lines that are not an evaluation record

    @property
    def status(self) -> str:
        return str(self.results.get("status") or "ok")

    @property
    def error(self) -> str:
        return str(self.results.get("error") or "")

    @property
    def optimism(self) -> float | None:
        """The best strategy's ``optimism`` (learning fitness − fresh-seed fitness), if recorded."""
        value = self._strategy(self.best_strategy).get("optimism")
        return float(value) if _is_number(value) else None

    def worse_than_start(self) -> tuple[list[str], int] | None:
        """(strategies whose fresh-seed fitness is below their ``start_fitness``, strategies that
        record both); None when none records ``start_fitness``."""
        worse, known = [], 0
        for name, entry in (self.results.get("strategies") or {}).items():
            start, final = (entry or {}).get("start_fitness"), (entry or {}).get("fitness")
            if _is_number(start) and _is_number(final):
                known += 1
                if final < start:
                    worse.append(name)
        return (worse, known) if known else None

    def _strategy(self, name: str | None) -> dict[str, Any]:
        entry = (self.results.get("strategies") or {}).get(name or "")
        return entry if isinstance(entry, dict) else {}

    @property
    def final_fitness(self) -> float:
        best = (self.results.get("best") or {}).get("fitness")
        return float(best) if best is not None else math.nan

    @property
    def evaluations(self) -> int:
        return int(self.results.get("evaluations", self.last_index + 1))

    @property
    def best_strategy(self) -> str | None:
        return (self.results.get("best") or {}).get("strategy")

    def successes(self, key: str) -> tuple[int, int] | None:
        """(successes, experiments) of the best strategy's re-evaluation by ``summary[key]``;
        None when no re-evaluation experiment records ``key``."""
        entry = self._strategy(self.best_strategy)
        experiments = (entry.get("reevaluation") or {}).get("experiments") or []
        flags = [e["summary"][key] for e in experiments
                 if isinstance(e, dict) and isinstance(e.get("summary"), dict) and key in e["summary"]]
        if not flags:
            return None
        return sum(bool(f) for f in flags), len(flags)

    def evaluations_to(self, target: float) -> int | None:
        """Evaluations used when the best-so-far center fitness first reaches ``target``."""
        for index, fitness in self.centers:
            if fitness >= target:
                return index + 1
        return None

    def best_so_far(self, length: int) -> np.ndarray:
        """Best-so-far center fitness at evaluation indices 0..length-1 (NaN before the first)."""
        curve = np.full(length, np.nan)
        best = -math.inf
        points = iter(self.centers)
        nxt = next(points, None)
        for i in range(length):
            while nxt is not None and nxt[0] <= i:
                best = max(best, nxt[1])
                nxt = next(points, None)
            if best > -math.inf:
                curve[i] = best
        return curve


@dataclass
class Group:
    """The runs of one configuration (same overrides but for the seed)."""

    key: tuple[str, ...]
    runs: list[Run] = field(default_factory=list)
    label: str = ""


# -- reading -------------------------------------------------------------------------------------


def unfinished_run_dirs(dirs: Sequence[str | Path]) -> list[Path]:
    """Hydra job directories (with ``.hydra/``) below ``dirs`` that have no results.json: failed jobs."""
    return sorted(p.parent for d in map(Path, dirs) if d.is_dir() for p in d.rglob(".hydra")
                  if not (p.parent / "results.json").is_file())


def find_run_dirs(dirs: Sequence[str | Path]) -> list[Path]:
    """Run directories in ``dirs``: each one itself, or every directory below it with a results.json."""
    found: list[Path] = []
    for d in map(Path, dirs):
        if not d.exists():
            raise CompareError(f"no such directory: {d}")
        if d.is_file() and d.name == "results.json":
            found.append(d.parent)
            continue
        if not d.is_dir():
            raise CompareError(f"not a run directory: {d} (give a run directory, its results.json, or a multirun directory)")
        if (d / "results.json").is_file():
            found.append(d)
            continue
        below = sorted(p.parent for p in d.rglob("results.json"))
        if not below:
            raise CompareError(f"no runs in {d}: no results.json in it or below it "
                               "(give a Hydra multirun directory or run directories)")
        found.extend(below)
    return list(dict.fromkeys(found))


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _kind(value: Any) -> str:
    return {dict: "object", list: "list", str: "string", bool: "boolean", type(None): "null"}.get(
        type(value), "number" if isinstance(value, (int, float)) else type(value).__name__)


def check_results(results: Any, where: str = "results.json") -> None:
    """Raise ``BrokenRun`` unless ``results`` looks like a finished (or stopped) run's results.json
    (beyond ``pgrc.records.load_results``' checks: the types of what a comparison reads)."""
    try:
        _check_results(results)
    except BrokenRun as exc:
        raise BrokenRun(f"{where}: {exc}") from None


def _check_results(results: Any) -> None:
    if not isinstance(results, dict):
        raise BrokenRun(f"holds a JSON {_kind(results)}, not an object: not a pgrc results.json")
    missing = [k for k in ("best", "strategies") if k not in results]
    if missing:
        raise BrokenRun(f"has no {' or '.join(repr(k) for k in missing)} (keys: {', '.join(map(str, results)) or 'none'}): "
                        "a partial results.json, not a finished pgrc run")
    for key in ("best", "strategies"):
        if not isinstance(results[key], dict):
            raise BrokenRun(f"'{key}' is a JSON {_kind(results[key])}, not an object")
    fitness = results["best"].get("fitness")
    if fitness is not None and (not isinstance(fitness, (int, float)) or isinstance(fitness, bool)):
        raise BrokenRun(f"best.fitness={fitness!r} is not a number")
    evaluations = results.get("evaluations")
    if evaluations is not None and (not isinstance(evaluations, int) or isinstance(evaluations, bool) or evaluations < 0):
        raise BrokenRun(f"evaluations={evaluations!r} is not a count")
    for name, entry in results["strategies"].items():
        if not isinstance(entry, dict):
            raise BrokenRun(f"strategies.{name} is a JSON {_kind(entry)}, not an object")
    if not isinstance(results.get("status", "ok"), str):
        raise BrokenRun(f"status={results['status']!r} is not a string")


def load_run(path: Path) -> Run:
    """Read one run directory; ``BrokenRun`` (one line) when it cannot be compared."""
    from .errors import PgrcError
    from .records import load_results

    try:
        results = load_results(path / "results.json")  # the shared reader: one line on what is wrong
    except PgrcError as exc:
        raise BrokenRun(str(exc)) from None
    except OSError as exc:
        raise BrokenRun(f"{path / 'results.json'}: cannot read it ({exc})") from None
    check_results(results, str(path / "results.json"))
    overrides: list[str] = []
    overrides_file = path / ".hydra" / "overrides.yaml"
    if overrides_file.is_file():
        import yaml

        try:
            loaded = yaml.safe_load(overrides_file.read_text(encoding="utf-8")) or []
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise BrokenRun(f"{overrides_file}: cannot read it ({' '.join(str(exc).split())})") from None
        if not isinstance(loaded, list):
            raise BrokenRun(f"{overrides_file}: holds a {_kind(loaded)}, not a list of overrides")
        overrides = [str(o) for o in loaded]
    centers, last, bad = [], -1, 0
    journal = path / "evaluations.jsonl"
    if journal.is_file():
        from .journal import read_chain, verify_run

        try:  # an edited line, or a journal that is not the one the run ended with: refused
            verify_run(path, results)
            records = read_chain(journal)[0]
        except PgrcError as exc:
            raise BrokenRun(str(exc)) from None
        for e in records:
            index = e.get("index") if isinstance(e, dict) else None
            if not isinstance(index, int) or isinstance(index, bool) or index < 0:
                bad += 1
                continue
            last = max(last, index)
            fit = e.get("fitness")
            if e.get("role") == "center" and _is_number(fit):
                centers.append((index, float(fit)))
    centers.sort()
    return Run(path, overrides, results, centers, last, bad)


def is_seed_override(override: str) -> bool:
    return override.split("=", 1)[0].lstrip("+~") == "seed"


def group_runs(runs: list[Run]) -> list[Group]:
    """Group by the overrides without ``seed=``; label each group by the overrides that differ."""
    groups: dict[tuple[str, ...], Group] = {}
    for run in runs:
        key = tuple(sorted(o for o in run.overrides if not is_seed_override(o)))
        groups.setdefault(key, Group(key)).runs.append(run)
    common = set.intersection(*(set(g.key) for g in groups.values())) if len(groups) > 1 else set()
    for g in groups.values():
        g.label = " ".join(o for o in g.key if o not in common) or "(defaults)"
    return list(groups.values())


# -- statistics ----------------------------------------------------------------------------------


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    vals = [v for v in values if math.isfinite(v)]
    if not vals:
        return math.nan, math.nan
    return statistics.fmean(vals), (statistics.stdev(vals) if len(vals) > 1 else 0.0)


def default_target(groups: list[Group]) -> float:
    """90 % of the best configuration's mean final fitness."""
    best = max((mean_std([r.final_fitness for r in g.runs])[0] for g in groups), default=math.nan)
    if not math.isfinite(best):
        raise CompareError("no run has a final fitness (results.json best.fitness); nothing to compare")
    return best - 0.1 * abs(best)


def summarize(group: Group, target: float, success: str = "goal") -> dict[str, Any]:
    final_mean, final_std = mean_std([r.final_fitness for r in group.runs])
    evals_mean, evals_std = mean_std([float(r.evaluations) for r in group.runs])
    reached = [n for n in (r.evaluations_to(target) for r in group.runs) if n is not None]
    strategies = Counter(r.best_strategy for r in group.runs if r.best_strategy)
    hits = [r.successes(success) for r in group.runs]
    optimism = [o for o in (r.optimism for r in group.runs) if o is not None]
    starts = [w for w in (r.worse_than_start() for r in group.runs) if w is not None]
    worse = Counter(name for names, _ in starts for name in names)
    return {
        "configuration": group.label,
        "overrides": list(group.key),
        "seeds": len(group.runs),
        "not_ok": dict(Counter(r.status for r in group.runs if r.status != "ok")),
        "optimism": dict(zip(("mean", "std"), mean_std(optimism)), seeds=len(optimism)) if optimism else None,
        "worse_than_start": {"strategies": dict(sorted(worse.items())), "count": sum(worse.values()),
                             "of": sum(n for _, n in starts)} if starts else None,
        "final_fitness": {"mean": final_mean, "std": final_std},
        "evaluations": {"mean": evals_mean, "std": evals_std},
        "to_target": {"median": statistics.median(reached) if reached else None, "reached": len(reached)},
        "best_strategy": strategies.most_common(1)[0][0] if strategies else None,
        "success": {"key": success, "per_seed": [list(h) if h else None for h in hits]}
        if any(hits) else None,
    }


# -- output --------------------------------------------------------------------------------------


def print_table(rows: list[dict[str, Any]], target: float, console: Any) -> None:
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"pgrc-compare (target fitness {target:.4g})")  # cells escaped: overrides hold [...]
    # in a narrow terminal the cells wrap; the configuration column keeps room for its name
    table.add_column("configuration", overflow="fold", min_width=16, ratio=3)
    for header in ("seeds", "final fitness", "evaluations", "to target\n(reached)"):
        table.add_column(header, justify="right", overflow="fold", ratio=1)
    table.add_column("best", overflow="fold", ratio=1)
    success = next((r["success"]["key"] for r in rows if r.get("success")), None)
    if success:
        table.add_column(f"{success}s of the best\n(per seed)", overflow="fold", ratio=2)
    optimism = any(r.get("optimism") for r in rows)
    if optimism:
        table.add_column("optimism\n(best)", justify="right", overflow="fold", ratio=1)
    worse = any(r.get("worse_than_start") for r in rows)
    if worse:
        table.add_column("worse than\nstart", overflow="fold", ratio=1)
    for r in rows:
        f, e, t = r["final_fitness"], r["evaluations"], r["to_target"]
        flags = ", ".join(f"{n} {status}" for status, n in sorted(r.get("not_ok", {}).items()))
        table.add_row(
            escape(r["configuration"]), str(r["seeds"]) + (f" ({flags})" if flags else ""),
            f"{f['mean']:.3f} ± {f['std']:.3f}",
            f"{e['mean']:.0f} ± {e['std']:.0f}",
            f"{'—' if t['median'] is None else format(t['median'], 'g')} ({t['reached']}/{r['seeds']})",
            escape(r["best_strategy"] or "—"),
            *([_successes_cell(r.get("success"))] if success else []),
            *([_optimism_cell(r.get("optimism"))] if optimism else []),
            *([escape(_worse_cell(r.get("worse_than_start")))] if worse else []),
        )
    console.print(table)
    console.print("final fitness: results.json best.fitness (re-evaluated on fresh seeds); evaluations: the "
                  "learning budget used; to target: median evaluations until the best-so-far center fitness "
                  "reached the target, over the seeds that reached it; best: the most frequent best strategy"
                  + (f"; {success}s: per seed, the best strategy's re-evaluation experiments with "
                     f"summary.{success} true" if success else "")
                  + ("; optimism: the best strategy's learning fitness minus its fresh-seed fitness"
                     if optimism else "")
                  + ("; worse than start: strategies (× seeds) whose fresh-seed fitness ended below their "
                     "start point's, of all strategy runs" if worse else ""), markup=False)


def _optimism_cell(optimism: dict[str, Any] | None) -> str:
    return "—" if not optimism else f"{optimism['mean']:+.3f} ± {optimism['std']:.3f}"


def _worse_cell(worse: dict[str, Any] | None) -> str:
    if not worse:
        return "—"
    names = ", ".join(f"{n}×{k}" if k > 1 else n for n, k in worse["strategies"].items())
    return f"{worse['count']}/{worse['of']}" + (f": {names}" if names else "")


def _successes_cell(success: dict[str, Any] | None) -> str:
    if not success:
        return "—"
    cells = [f"{h[0]}/{h[1]}" if h else "—" for h in success["per_seed"]]
    done = [h for h in success["per_seed"] if h]
    total = sum(h[0] for h in done) / max(1, sum(h[1] for h in done))
    return f"{', '.join(cells)} ({total:.0%})"


def plot(groups: list[Group], target: float, out: Path, title: str) -> Path:
    """Learning curves, mean ± std over seeds per configuration, to ``out`` (PNG, Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    length = max(r.last_index + 1 for g in groups for r in g.runs)
    x = np.arange(length)
    for g in groups:
        curves = np.array([r.best_so_far(length) for r in g.runs])
        ok = ~np.all(np.isnan(curves), axis=0)
        if not ok.any():
            continue
        mean = np.nanmean(curves[:, ok], axis=0)
        std = np.nanstd(curves[:, ok], axis=0)
        (line,) = ax.plot(x[ok], mean, label=f"{g.label} (n={len(g.runs)})")
        ax.fill_between(x[ok], mean - std, mean + std, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.axhline(target, color="gray", linestyle="--", linewidth=1, label=f"target {target:.3g}")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("best-so-far center fitness")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    return out


# -- command -------------------------------------------------------------------------------------


def read_runs(dirs: Sequence[str | Path], include_stopped: bool = False
              ) -> tuple[list[Run], list[tuple[Path, str]], list[Run]]:
    """(runs to compare, skipped (path, reason), runs whose status is not ok). Raises
    ``CompareError`` (one line) when nothing is left to compare."""
    runs, skipped = [], []
    for path in find_run_dirs(dirs):
        try:
            runs.append(load_run(path))
        except BrokenRun as exc:
            skipped.append((path, str(exc)))
    not_ok = [r for r in runs if r.status != "ok"]
    counted = runs if include_stopped else [r for r in runs if r.status == "ok"]
    if not counted:
        problems = [why for _, why in skipped]
        problems += [f"{r.path} ended with status '{r.status}'" for r in not_ok]
        if len(problems) == 1:
            raise CompareError(problems[0] + ("; --include-stopped compares it" if not_ok else ""))
        raise CompareError(f"no run to compare in {', '.join(map(str, dirs))}: {len(skipped)} skipped as broken, "
                           f"{len(not_ok)} not ok ({problems[0]}; ...)"
                           + ("; --include-stopped compares the stopped ones" if not_ok else ""))
    return counted, skipped, not_ok


def compare(dirs: Sequence[str | Path], target: float | None = None, output: str | Path | None = None,
            console: Any = None, success: str = "goal", include_stopped: bool = False) -> dict[str, Any]:
    """Read the runs in ``dirs``, print the table, write the plot; return the summary."""
    from rich.console import Console

    console = console or Console()
    runs, skipped, not_ok = read_runs(dirs, include_stopped)
    groups = group_runs(runs)
    if target is None:
        target = default_target(groups)
    rows = [summarize(g, target, success) for g in groups]
    print_table(rows, target, console)
    out = Path(output) if output is not None else (Path(dirs[0]) if len(dirs) == 1 else Path.cwd()) / "compare.png"
    plot(groups, target, out, title=", ".join(str(d) for d in dirs)[-80:])
    note = dict(markup=False, highlight=False, soft_wrap=True)  # paths as they are, one line each
    console.print(f"{len(runs)} runs, {len(groups)} configurations; learning curves: {out}", **note)
    for path, why in skipped:
        console.print(f"skipped {path}: {why}", **note)
    for r in not_ok:
        verb = "counted, flagged" if include_stopped else "not counted (--include-stopped counts it)"
        console.print(f"{verb}: {r.path}: status '{r.status}'" + (f" ({r.error})" if r.error else ""), **note)
    for r in runs:
        if r.bad_journal_lines:
            console.print(f"note: {r.path / 'evaluations.jsonl'}: {r.bad_journal_lines} unreadable line(s) skipped "
                          "(an interrupted write?)", **note)
    unfinished = unfinished_run_dirs(dirs)
    if unfinished:
        console.print(f"not compared, no results.json (failed or unfinished): {', '.join(map(str, unfinished))}",
                      **note)
    return {"target": target, "configurations": rows, "plot": str(out), "unfinished": [str(p) for p in unfinished],
            "skipped": [{"path": str(p), "reason": why} for p, why in skipped],
            "not_ok": [{"path": str(r.path), "status": r.status, "error": r.error} for r in not_ok]}


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("dirs", nargs="+", metavar="DIR",
                        help="a Hydra multirun directory, or run directories (with results.json)")
    parser.add_argument("--target", type=float, default=None,
                        help="target fitness for 'evals to target' (default: 90%% of the best mean final fitness)")
    parser.add_argument("--output", "-o", default=None,
                        help="where to write the learning-curve plot (default: DIR/compare.png)")
    parser.add_argument("--success", default="goal", metavar="KEY",
                        help="experiment summary flag counted in the best strategy's re-evaluation (default: goal)")
    parser.add_argument("--include-stopped", action="store_true",
                        help="also count runs whose status is not ok (stopped by faults, interrupted), flagged")
    args = parser.parse_args(argv)
    try:
        compare(args.dirs, args.target, args.output, success=args.success, include_stopped=args.include_stopped)
    except CompareError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
