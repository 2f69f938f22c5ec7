"""Where learning starts: the ``start`` config, resolved to one raw value per parameter.

    start.from=default              the parameter groups' initial values (the hand-tuned ⁰X)
    start.from=reference            a start the world names (its ``starts()``; the soccer world's
                                    ``reference`` is the best kick known)
    start.from=RUN_DIR              the best strategy of an earlier run (its results.json, or its
                                    best_params.yaml); if the run learns other strategies than
                                    that one, the best of the earlier run's that it learns
    start=RUN_DIR                   the same (short spelling)
    start.from=RUN_DIR:S4           strategy S4 of that run
    start.from=RUN_DIR/results.json the same as RUN_DIR (…/results.json:S4 too)
    start.from=FILE.yaml            a best_params.yaml (its ``best`` strategy), FILE.yaml:S4 one of them
    start.set.kick.k1_tilt1=-1.1    one parameter on top, raw units, checked against its bounds

A start names values in raw units (rad, m, s, as the parameter groups define them). Parameters the
source does not name keep their initial values (e.g. the paper's added θ_BK,24); a value outside
its parameter's bounds (search window) is refused in one line, never clipped silently.

Every run writes ``best_params.yaml`` (``write_best_params``): per strategy its best parameters
in raw units, grouped as the behaviors read them, ready to load on a robot or to start from.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from pgrc.errors import ConfigError, one_line
from pgrc.params import ParameterSpace, split_groups

BUILTIN = "default"


@dataclass
class StartConfig:
    from_: str = BUILTIN  # default | a name the world gives (reference) | RUN_DIR | RUN_DIR:STRATEGY | FILE.yaml[:STRATEGY]
    set: dict[str, Any] = field(default_factory=dict)  # {group: {param: raw value}} or {"group.param": value}, on top


def start_overrides(argv: list[str]) -> list[str]:
    """The command line's ``start.from=X`` and ``start.set.g.p=v`` as the schema spells them
    (``start.from_=X``, ``+start.set.g.p=v``: ``from`` is a Python keyword, and ``set`` is an open
    dict); anything else is left alone."""
    out = []
    for a in argv:
        if a.startswith("start.from="):
            a = "start.from_=" + a[len("start.from="):]
        elif a.startswith("start="):  # the short spelling (experiment=robot's docs): start=RUN_DIR
            a = "start.from_=" + a[len("start="):]
        elif a.startswith("start.set.") and "=" in a:
            a = "+" + a
        out.append(a)
    return out


def flatten_set(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{"kick": {"k1_tilt1": -1.1}} or {"kick.k1_tilt1": -1.1} → {"kick.k1_tilt1": -1.1}."""
    out: dict[str, Any] = {}
    for key, value in dict(values).items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_set(value, name + "."))
        else:
            out[name] = value
    return out


def _split_source(source: str) -> tuple[str, str | None]:
    """'out/run:S4' → ('out/run', 'S4'); a Windows drive letter or a bare path keeps its colons."""
    path, sep, strategy = source.rpartition(":")
    if sep and path and strategy and "/" not in strategy and "\\" not in strategy and len(path) > 1:
        return path, strategy
    return source, None


def _load_yaml(path: Path, source: str) -> Any:
    from omegaconf import OmegaConf

    from pgrc.errors import PgrcError
    from pgrc.runs import runfiles

    try:
        text = runfiles.read_text(path)  # a regular file only, bounded
    except PgrcError as exc:
        raise ConfigError(f"start.from={source}: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"start.from={source}: cannot read {path} ({one_line(exc)})") from None
    try:
        return OmegaConf.to_container(OmegaConf.create(text))
    except Exception as exc:
        raise ConfigError(f"start.from={source}: {path} is not valid YAML ({_one_line(exc)})") from None


def _one_line(exc: BaseException) -> str:
    """A parser's message in one line: YAML's problem and where, not its context lines."""
    mark, problem = getattr(exc, "problem_mark", None), getattr(exc, "problem", None)
    if mark is not None and problem:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return one_line(exc)


def _results_entries(results: Path, source: str) -> tuple[dict[str, dict[str, Any]], str | None, dict[str, Any]]:
    """A results.json's strategies ({name: {params, fitness}}), its best, and what else it says."""
    from pgrc.errors import PgrcError
    from pgrc.runs import runfiles
    from pgrc.runs.journal import verify_run

    try:
        res = runfiles.read_json(results)  # a regular file only, bounded
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"start.from={source}: {results} is not valid JSON ({exc})") from None
    except PgrcError as exc:
        raise ConfigError(f"start.from={source}: {exc}") from None
    try:  # the run as it was written: results.json's digest, the journal's chains
        verify_run(results.parent, res)
    except PgrcError as exc:
        raise ConfigError(f"start.from={source}: {exc}") from None
    strategies = res.get("strategies") if isinstance(res, dict) else None
    if not isinstance(strategies, dict) or not all(isinstance(e, dict) for e in strategies.values()):
        raise ConfigError(f"start.from={source}: {results} is not a pgrc results.json (no 'strategies' mapping "
                          "of strategy entries); valid: the directory of a finished pgrc run")
    entries = {n: {"params": e.get("params"), "fitness": e.get("fitness"), "frozen": _frozen_by(e)}
               for n, e in strategies.items()}
    best = res.get("best")
    return entries, best.get("strategy") if isinstance(best, dict) else None, {"scenario": res.get("scenario")}


def _frozen_by(entry: dict[str, Any]) -> dict[str, str]:
    """A strategy's frozen parameters over its layers, with their evidence (results.json
    ``layers.N.frozen_by``; pgrc.learning.exact): what a session started from this run starts with."""
    out: dict[str, str] = {}
    layers = entry.get("layers")
    for layer in (layers.values() if isinstance(layers, dict) else ()):
        frozen = layer.get("frozen_by") if isinstance(layer, dict) else None
        if isinstance(frozen, dict):
            out.update({str(k): str(v) for k, v in frozen.items()})
    return out


def _from_run(source: str, learning: list[str] | None = None) -> tuple[dict[str, float], dict[str, Any]]:
    """Values and provenance from a run directory or a best_params.yaml: a named strategy, else the
    best of the earlier run's strategies that this run learns, else its best overall."""
    where, strategy = _split_source(source)
    path = Path(where)
    about: dict[str, Any] = {}
    if path.is_dir():
        results, best_params = path / "results.json", path / "best_params.yaml"
        if os.path.lexists(results):
            entries, best, about = _results_entries(results, source)
        elif os.path.lexists(best_params):
            entries, best, about = _best_params_entries(best_params, source)
        elif (path / "run.json").is_file() or (path / "evaluations.jsonl").is_file():
            raise ConfigError(f"start.from={source}: the run in {path} has not finished (no results.json); "
                              f"finish it with 'pgrc-resume {path}', or start from a finished run")
        else:
            raise ConfigError(f"start.from={source}: {path} holds neither results.json nor best_params.yaml; "
                              "valid: default, a named start, RUN_DIR, RUN_DIR:STRATEGY, FILE.yaml")
    elif path.name == "results.json" and os.path.lexists(path):  # a run's results.json: the run it ends
        entries, best, about = _results_entries(path, source)
    elif path.is_file() and path.suffix in (".yaml", ".yml"):
        entries, best, about = _best_params_entries(path, source)
    else:
        what = "no such file or directory" if not path.exists() else "not a run directory or a best_params.yaml"
        raise ConfigError(
            f"start.from={source}: {what}; valid: default, a named start, RUN_DIR, RUN_DIR:STRATEGY, FILE.yaml"
        )
    if strategy is None and learning:
        mine = [n for n in entries if n in learning and entries[n].get("fitness") is not None]
        if mine and best not in learning:
            best = max(mine, key=lambda n: entries[n]["fitness"])
    name = strategy or best
    if name not in entries:
        known = ", ".join(entries) or "none"
        what = f"strategy '{strategy}'" if strategy else "a best strategy"
        raise ConfigError(f"start.from={source}: the run has no {what}; its strategies: {known}")
    params = entries[name].get("params")
    if not params:
        raise ConfigError(f"start.from={source}: strategy {name} of that run has no parameters (did it stop early?)")
    if not isinstance(params, dict):
        raise ConfigError(f"start.from={source}: strategy {name}'s params are {type(params).__name__}, not a "
                          "mapping of parameters to values")
    values = flatten_set(params)
    info = {"run": str(path), "strategy": name, "fitness": entries[name].get("fitness")}
    if entries[name].get("frozen"):
        info["frozen"] = entries[name]["frozen"]  # its frozen set and evidence (pgrc.learning.exact, transfer)
    if about.get("scenario"):
        info["scenario"] = about["scenario"]
    return {k: v for k, v in values.items()}, info


def _best_params_entries(path: Path, source: str) -> tuple[dict[str, dict[str, Any]], str | None, dict[str, Any]]:
    data = _load_yaml(path, source)
    if (not isinstance(data, dict) or not isinstance(data.get("strategies"), dict)
            or not all(isinstance(e, dict) for e in data["strategies"].values())):
        raise ConfigError(f"start.from={source}: {path} is not a best_params.yaml (no 'strategies' section "
                          "of strategy entries)")
    return dict(data["strategies"]), data.get("best"), {"scenario": data.get("scenario")}


def resolve_start(
    start: StartConfig | Mapping[str, Any] | None,
    space: ParameterSpace,
    named: Callable[[], Mapping[str, Mapping[str, float]]] | Mapping[str, Mapping[str, float]] | None = None,
    strategies: list[str] | None = None,
) -> tuple[np.ndarray, dict[str, Any]]:
    """The raw start value of every parameter of ``space`` (in its order) and what results.json
    records of it: ``{"from", "set", "source", "values"}``.

    ``named`` gives the world's named starts ({name: {qualified parameter: raw value}}), e.g. the
    scenario's ``starts`` method; the engine stays world-agnostic."""
    if start is None:
        start = StartConfig()
    elif isinstance(start, Mapping):
        start = StartConfig(from_=start.get("from_", start.get("from", BUILTIN)), set=dict(start.get("set") or {}))
    source_name = str(start.from_ if start.from_ is not None else BUILTIN).strip() or BUILTIN
    starts = dict((named() if callable(named) else named) or {})
    raw = np.array(space.init, float)
    info: dict[str, Any] = {"from": source_name, "set": flatten_set(start.set or {})}
    if source_name == BUILTIN:
        values, info["source"] = {}, {"kind": "default"}
    elif source_name in starts:
        values, info["source"] = dict(starts[source_name]), {"kind": "named", "name": source_name}
    else:
        looks_like_path = any(c in source_name for c in "/\\.") or Path(_split_source(source_name)[0]).exists()
        if not looks_like_path:
            valid = ", ".join([BUILTIN, *starts, "RUN_DIR", "RUN_DIR:STRATEGY"])
            raise ConfigError(f"start.from={source_name}: unknown start; valid: {valid}")
        values, src = _from_run(source_name, strategies)
        info["source"] = {"kind": "run", **src}
    try:
        loaded = _apply(raw, space, values, "", strict_names=False)
    except ConfigError as exc:
        made = info["source"].get("scenario")
        raise ConfigError(f"start.from={source_name}: {exc}" + (f" (that run's scenario: {made})" if made else "")) from None
    _apply(raw, space, info["set"], "start.set", strict_names=True)
    info["source"]["ignored"] = sorted(set(values) - set(loaded))  # names the space does not have (other groups)
    info["values"] = {n: float(v) for n, v in zip(space.names, raw)}
    return raw, info


def _apply(raw: np.ndarray, space: ParameterSpace, values: Mapping[str, Any], key: str, strict_names: bool) -> list[str]:
    """Write ``values`` into ``raw``; a value outside its bounds (or, when strict, an unknown name) → ConfigError.
    ``key`` prefixes the names in messages (``start.set``; empty: the bare names)."""
    used = []
    for name, value in values.items():
        where = f"{key}.{name}" if key else name
        if name not in space.names:
            if strict_names:
                raise ConfigError(
                    f"{where}: not a parameter of this run; valid: group.param of {', '.join(sorted({n.split('.')[0] for n in space.names}))}"
                    f" (e.g. {space.names[0]})"
                )
            continue
        i = space.index(name)
        lo, hi = float(space.low[i]), float(space.high[i])
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}={value!r} is invalid; a number in [{lo:.6g}, {hi:.6g}]") from None
        tol = 1e-9 * (hi - lo)
        if not math.isfinite(v):
            raise ConfigError(f"{where}={value!r} is invalid; a finite number in [{lo:.6g}, {hi:.6g}] (raw units)")
        if not lo - tol <= v <= hi + tol:
            raise ConfigError(f"{where}={value!r} is invalid; outside its bounds [{lo:.6g}, {hi:.6g}] (raw units)")
        raw[i] = min(hi, max(lo, v))
        used.append(name)
    return used


def best_params(results: Mapping[str, Any]) -> dict[str, Any]:
    """best_params.yaml's content from results.json's: per strategy its parameters by group."""
    strategies = {}
    for name, e in (results.get("strategies") or {}).items():
        if e.get("params") is None:
            continue
        strategies[name] = {
            "behaviors": list(e.get("behaviors") or []),
            "fitness": None if e.get("fitness") is None else float(e["fitness"]),
            "params": split_groups({k: float(v) for k, v in e["params"].items()}),
        }
    return {
        "best": (results.get("best") or {}).get("strategy"),
        "algorithm": results.get("algorithm"),
        "seed": results.get("seed"),
        "scenario": results.get("scenario"),
        "start": (results.get("start") or {}).get("from"),
        "strategies": strategies,
    }


def write_best_params(run_dir: str | Path, results: Mapping[str, Any]) -> Path:
    """Write ``run_dir/best_params.yaml`` (raw units: rad, m, s); return its path."""
    from omegaconf import OmegaConf

    path = Path(run_dir) / "best_params.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    header = (
        "# Each strategy's best parameters, raw units (rad, m, s), grouped as the behaviors read them.\n"
        "# Start a run from them: pgrc start.from=RUN_DIR (the best strategy) or start.from=RUN_DIR:S4\n"
    )
    from pgrc.runs import runfiles

    runfiles.write_atomic(path, header + OmegaConf.to_yaml(OmegaConf.create(best_params(results))))
    return path
