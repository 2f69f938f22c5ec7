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

``DIR/compare.png`` gets the learning curves: best-so-far center fitness against the evaluation
index, the mean over seeds with a ±std band per configuration. A run that has stopped (budget
spent or converged) keeps its last best-so-far value to the end of the axis. Center fitness is
scored with the terms of its layer, so the curve steps up at each layer.
"""

from __future__ import annotations

import argparse
import json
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


@dataclass
class Run:
    """One run directory, as far as a comparison needs it."""

    path: Path
    overrides: list[str]
    results: dict[str, Any]
    centers: list[tuple[int, float]]  # (evaluation index, center fitness), in index order
    last_index: int  # the run's last evaluation index (-1: none)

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
        entry = (self.results.get("strategies") or {}).get(self.best_strategy or "", {})
        experiments = (entry.get("reevaluation") or {}).get("experiments") or []
        flags = [e["summary"][key] for e in experiments if key in (e.get("summary") or {})]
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
        if not d.is_dir():
            raise CompareError(f"not a directory: {d} (give a run or multirun directory)")
        if (d / "results.json").is_file():
            found.append(d)
            continue
        below = sorted(p.parent for p in d.rglob("results.json"))
        if not below:
            raise CompareError(f"no runs in {d}: no results.json in it or below it "
                               "(give a Hydra multirun directory or run directories)")
        found.extend(below)
    return list(dict.fromkeys(found))


def load_run(path: Path) -> Run:
    try:
        results = json.loads((path / "results.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CompareError(f"{path / 'results.json'}: cannot read it ({exc})") from None
    overrides: list[str] = []
    overrides_file = path / ".hydra" / "overrides.yaml"
    if overrides_file.is_file():
        import yaml

        overrides = [str(o) for o in (yaml.safe_load(overrides_file.read_text()) or [])]
    centers, last = [], -1
    journal = path / "evaluations.jsonl"
    if journal.is_file():
        with journal.open() as f:
            for line in f:
                if not line.strip():
                    continue
                try:
                    e = json.loads(line)
                except json.JSONDecodeError:  # the last line of an interrupted run
                    continue
                last = max(last, int(e["index"]))
                fit = e.get("fitness")
                if e.get("role") == "center" and fit is not None and math.isfinite(fit):
                    centers.append((int(e["index"]), float(fit)))
    centers.sort()
    return Run(path, overrides, results, centers, last)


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
    return {
        "configuration": group.label,
        "overrides": list(group.key),
        "seeds": len(group.runs),
        "final_fitness": {"mean": final_mean, "std": final_std},
        "evaluations": {"mean": evals_mean, "std": evals_std},
        "to_target": {"median": statistics.median(reached) if reached else None, "reached": len(reached)},
        "best_strategy": strategies.most_common(1)[0][0] if strategies else None,
        "success": {"key": success, "per_seed": [list(h) if h else None for h in hits]}
        if any(hits) else None,
    }


# -- output --------------------------------------------------------------------------------------


def print_table(rows: list[dict[str, Any]], target: float, console: Any) -> None:
    from rich.table import Table

    table = Table(title=f"pgrc-compare (target fitness {target:.4g})")
    # in a narrow terminal the cells wrap; the configuration column keeps room for its name
    table.add_column("configuration", overflow="fold", min_width=16, ratio=3)
    for header in ("seeds", "final fitness", "evaluations", "to target\n(reached)"):
        table.add_column(header, justify="right", overflow="fold", ratio=1)
    table.add_column("best", overflow="fold", ratio=1)
    success = next((r["success"]["key"] for r in rows if r.get("success")), None)
    if success:
        table.add_column(f"{success}s of the best\n(per seed)", overflow="fold", ratio=2)
    for r in rows:
        f, e, t = r["final_fitness"], r["evaluations"], r["to_target"]
        table.add_row(
            r["configuration"], str(r["seeds"]), f"{f['mean']:.3f} ± {f['std']:.3f}",
            f"{e['mean']:.0f} ± {e['std']:.0f}",
            f"{'—' if t['median'] is None else format(t['median'], 'g')} ({t['reached']}/{r['seeds']})",
            r["best_strategy"] or "—",
            *([_successes_cell(r.get("success"))] if success else []),
        )
    console.print(table)
    console.print("final fitness: results.json best.fitness (re-evaluated on fresh seeds); evaluations: the "
                  "learning budget used; to target: median evaluations until the best-so-far center fitness "
                  "reached the target, over the seeds that reached it; best: the most frequent best strategy"
                  + (f"; {success}s: per seed, the best strategy's re-evaluation experiments with "
                     f"summary.{success} true" if success else ""))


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


def compare(dirs: Sequence[str | Path], target: float | None = None, output: str | Path | None = None,
            console: Any = None, success: str = "goal") -> dict[str, Any]:
    """Read the runs in ``dirs``, print the table, write the plot; return the summary."""
    from rich.console import Console

    console = console or Console()
    runs = [load_run(p) for p in find_run_dirs(dirs)]
    groups = group_runs(runs)
    if target is None:
        target = default_target(groups)
    rows = [summarize(g, target, success) for g in groups]
    print_table(rows, target, console)
    out = Path(output) if output is not None else (Path(dirs[0]) if len(dirs) == 1 else Path.cwd()) / "compare.png"
    plot(groups, target, out, title=", ".join(str(d) for d in dirs)[-80:])
    console.print(f"{len(runs)} runs, {len(groups)} configurations; learning curves: {out}")
    unfinished = unfinished_run_dirs(dirs)
    if unfinished:
        console.print(f"not compared, no results.json (failed or unfinished): {', '.join(map(str, unfinished))}")
    return {"target": target, "configurations": rows, "plot": str(out), "unfinished": [str(p) for p in unfinished]}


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
    args = parser.parse_args(argv)
    try:
        compare(args.dirs, args.target, args.output, success=args.success)
    except CompareError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
