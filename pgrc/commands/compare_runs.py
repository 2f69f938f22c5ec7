"""The runs ``pgrc-compare`` compares (pgrc/commands/compare.py): finding a multirun's run directories,
reading each one's results.json and learning curve (``Run``), skipping a broken one with one line
(``BrokenRun``), and grouping the runs of one configuration over their seeds (``Group``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from pgrc.errors import one_line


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
    layer_starts: dict[int, int] = field(default_factory=dict)  # layer -> its first evaluation index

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
    (beyond ``pgrc.runs.records.load_results``' checks: the types of what a comparison reads)."""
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
    from pgrc.errors import PgrcError
    from pgrc.runs.records import load_results

    try:
        results = load_results(path / "results.json")  # the shared reader: one line on what is wrong
    except PgrcError as exc:
        raise BrokenRun(str(exc)) from None
    except OSError as exc:
        raise BrokenRun(f"{path / 'results.json'}: cannot read it ({exc})") from None
    check_results(results, str(path / "results.json"))
    from pgrc.runs import runfiles
    from pgrc.runs.journal import read_chain, verify_run

    try:  # an edited results.json or journal line, or a journal that is not the one the run ended with: refused
        verify_run(path, results)
    except PgrcError as exc:
        raise BrokenRun(str(exc)) from None
    overrides: list[str] = []
    overrides_file = path / ".hydra" / "overrides.yaml"
    if overrides_file.is_file():
        import yaml

        try:
            loaded = yaml.safe_load(runfiles.read_text(overrides_file)) or []
        except (OSError, UnicodeDecodeError, yaml.YAMLError, RecursionError, PgrcError) as exc:
            raise BrokenRun(f"{overrides_file}: cannot read it ({one_line(exc)})") from None
        if not isinstance(loaded, list):
            raise BrokenRun(f"{overrides_file}: holds a {_kind(loaded)}, not a list of overrides")
        overrides = [str(o) for o in loaded]
    centers, last, bad, starts = [], -1, 0, {}
    journal = path / "evaluations.jsonl"
    if os.path.lexists(journal):
        try:
            records = read_chain(journal)[0]
        except PgrcError as exc:
            raise BrokenRun(str(exc)) from None
        for e in records:
            index = e.get("index") if isinstance(e, dict) else None
            if not isinstance(index, int) or isinstance(index, bool) or index < 0:
                bad += 1
                continue
            last = max(last, index)
            layer = e.get("layer")
            if isinstance(layer, int) and not isinstance(layer, bool):
                starts[layer] = min(starts.get(layer, index), index)
            fit = e.get("fitness")
            if e.get("role") == "center" and _is_number(fit):
                centers.append((index, float(fit)))
    centers.sort()
    return Run(path, overrides, results, centers, last, bad, starts)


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
