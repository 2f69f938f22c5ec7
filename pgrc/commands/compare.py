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
one line each (``--include-stopped`` counts it, flagged in the seeds column). Reading and grouping
the runs is pgrc/commands/compare_runs.py; the statistics, the table and the plot are here.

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
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from pgrc.commands.compare_runs import (
    CompareError,
    Group,
    group_runs,
    read_runs,
    unfinished_run_dirs,
)
from pgrc.commands.tables import print_whole
from pgrc.errors import PgrcError

PROG = "pgrc-compare"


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

    table = Table(title=f"pgrc-compare (target fitness {target:.4g}: see 'to target' below)")  # cells escaped: overrides hold [...]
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
    print_whole(console, table)  # also piped
    console.print("final fitness: results.json best.fitness (re-evaluated on fresh seeds); evaluations: the "
                  "learning budget used; to target: median evaluations until the best-so-far center fitness "
                  "reached the target fitness, over the seeds that reached it (the target: --target, else 90 % of "
                  "the best configuration's mean final fitness); best: the most frequent best strategy"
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
    ax.fill_between([], [], [], color="gray", alpha=0.2, linewidth=0, label="shaded: mean ± 1 std over the seeds")
    ax.axhline(target, color="gray", linestyle="--", linewidth=1, label=f"target {target:.3g}")
    # where each later layer starts (the median over the runs): its fitness counts more terms
    for layer in sorted({layer for g in groups for r in g.runs for layer in r.layer_starts})[1:]:
        at = [r.layer_starts[layer] for g in groups for r in g.runs if layer in r.layer_starts]
        ax.axvline(float(np.median(at)), color="black", linestyle=":", linewidth=1)
        ax.annotate(f"layer {layer}", (float(np.median(at)), 0.02), xycoords=("data", "axes fraction"),
                    xytext=(3, 0), textcoords="offset points", fontsize="small", rotation=90, va="bottom")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("best-so-far center fitness")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    import io

    from pgrc.runs import runfiles

    png = io.BytesIO()
    fig.savefig(png, dpi=120, format="png")
    out.parent.mkdir(parents=True, exist_ok=True)
    runfiles.write_file(out, png.getvalue())  # never through a link (symbolic or hard), never half written
    return out


# -- command -------------------------------------------------------------------------------------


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
    except (CompareError, PgrcError) as exc:  # PgrcError: the plot's file is a link (pgrc.runs.runfiles)
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
