"""Replay a learned strategy into Rerun: re-run its best parameters with ``record=True``.

``replay(run_dir, strategy, seed)`` reads the run's ``results.json`` (the strategy's ``behaviors``
and ``params``) and its scenario (name from ``results["scenario"]``, options from
``results["config"]["scenario"]`` if present, else Hydra's ``.hydra/config.yaml`` beside it),
runs one experiment and writes ``replay-<strategy>-seed<seed>.rrd`` in the run directory (or
shows it in a viewer). The pieces are plain functions: ``read_results``, ``run_experiment``
and ``replay_trace(scenario, chain_names, trace, rec)``, which logs a trace into any recording.

A run directory is data, not trusted code paths: replay imports nothing a run file names. The
installed plugins are loaded; a run that also imported plugin modules (its config's ``plugins``)
is replayed only when the user names those modules (``--plugin MODULE``, ``plugins=`` here), and
refused in one line otherwise. Before anything runs, every parameter of the
groups the strategy's behaviors read must be in ``results.json`` and inside its group's bounds
(``extra_parameters`` of the run config included). The recording's file name is built from the
strategy name with anything but letters, digits and ``_ . + -`` replaced, so it always lands in
the run directory. Each problem is one ``PgrcError`` line.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from pgrc.errors import PgrcError
from pgrc.world import Scenario, Trace

from . import entities as paths
from .blueprint import default_blueprint
from .mjcf_logger import WorldModel, log_static_world
from .rerun_sink import close_recording, open_recording
from .rollouts import log_rollout

#: The rollout replayed lives where the sink puts evaluation 0's first experiment.
REPLAY_EVALUATION, REPLAY_REPEAT = 0, 0


@dataclass
class RunResults:
    """What a replay needs from a run directory."""

    run_dir: Path
    scenario: str
    scenario_options: dict[str, Any]
    strategies: dict[str, dict[str, Any]]  # name -> {"behaviors": [...], "params": {...}}
    best: str | None = None
    raw: dict[str, Any] = field(default_factory=dict, repr=False)
    plugins: list[str] = field(default_factory=list)  # the run's extra plugin modules
    extra_parameters: dict[str, list[dict[str, Any]]] = field(default_factory=dict)

    def strategy(self, name: str | None) -> tuple[str, list[str], dict[str, float]]:
        """(name, behavior chain, parameters) of ``name``, or of the best strategy when None."""
        name = name or self.best
        if name not in self.strategies:
            raise PgrcError(f"replay: unknown strategy {name!r}; known: {', '.join(sorted(self.strategies))}")
        entry = self.strategies[name]
        if not isinstance(entry, Mapping):
            raise PgrcError(f"replay: results.json strategies.{name} is {type(entry).__name__}, not an object")
        if not entry.get("params"):
            raise PgrcError(f"replay: strategy {name!r} has no learned parameters in results.json")
        behaviors, params = entry.get("behaviors"), entry["params"]
        if not (isinstance(behaviors, list) and behaviors and all(isinstance(b, str) for b in behaviors)):
            raise PgrcError(f"replay: results.json strategies.{name}.behaviors={behaviors!r} is not a list of "
                            "behavior names")
        if not isinstance(params, Mapping):
            raise PgrcError(f"replay: results.json strategies.{name}.params is {type(params).__name__}, "
                            "not an object of {parameter: value}")
        return name, list(behaviors), dict(params)


def read_results(run_dir_or_results_json: str | Path) -> RunResults:
    """Read ``results.json`` (given directly or inside a run directory) and the scenario's options."""
    path = Path(run_dir_or_results_json)
    results_path = path / "results.json" if path.is_dir() else path
    from pgrc.runs import runfiles

    if not os.path.lexists(results_path):
        raise PgrcError(f"replay: no results.json at {results_path}")
    try:
        results = runfiles.read_json(results_path)  # a regular file only, bounded, nesting checked
    except runfiles.RunDirError as exc:
        raise PgrcError(f"replay: {exc}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PgrcError(f"replay: cannot read {results_path} ({exc}); is the run unfinished?") from None
    if not isinstance(results, dict):
        raise PgrcError(f"replay: {results_path} holds a JSON {_json_kind(results)}, not an object: "
                        "not a pgrc results.json")
    run_dir = results_path.parent
    run_config = results.get("config")
    if run_config is None:
        run_config = _hydra_config(run_dir) or {}
    if not isinstance(run_config, Mapping):
        raise PgrcError(f"replay: {results_path} 'config' is a JSON {_json_kind(run_config)}, not an object")
    config = _section(run_config, "scenario", results_path) or {}
    scenario = results.get("scenario")
    if isinstance(scenario, Mapping):
        config, scenario = scenario, scenario.get("name")
    scenario = scenario or config.get("name")
    if not scenario or not isinstance(scenario, str):
        raise PgrcError(f"replay: {results_path} names no scenario")
    options, strategies, best, plugins = (_or(config, "options", {}), _or(results, "strategies", {}),
                                          _or(results, "best", {}), _or(run_config, "plugins", []))
    extra = _section(run_config, "extra_parameters", results_path) or {}
    for key, value, kind in (("options", options, Mapping), ("strategies", strategies, Mapping),
                             ("best", best, Mapping), ("plugins", plugins, list)):
        if not isinstance(value, kind):
            raise PgrcError(f"replay: {results_path} '{key}' is a JSON {_json_kind(value)}, not "
                            f"{'an object' if kind is Mapping else 'a list'}")
    if not all(isinstance(m, str) for m in plugins):
        raise PgrcError(f"replay: {results_path} config.plugins={plugins!r} is not a list of module names")
    return RunResults(
        run_dir=run_dir,
        scenario=scenario,
        scenario_options=dict(options),
        strategies=dict(strategies),
        best=best.get("strategy"),
        raw=results,
        plugins=list(plugins),
        extra_parameters=dict(extra),
    )


def _or(mapping: Mapping[str, Any], key: str, default: Any) -> Any:
    """``mapping[key]``, or ``default`` when absent or null (an empty list stays a list: refused)."""
    value = mapping.get(key)
    return default if value is None else value


def _json_kind(value: Any) -> str:
    return {list: "list", str: "string", int: "number", float: "number", bool: "boolean",
            type(None): "null", dict: "object"}.get(type(value), type(value).__name__)


def _section(config: Mapping[str, Any], key: str, where: Path) -> dict[str, Any] | None:
    value = config.get(key)
    if value is not None and not isinstance(value, Mapping):
        raise PgrcError(f"replay: {where} config.{key} is a JSON {_json_kind(value)}, not an object")
    return dict(value) if value is not None else None


def _hydra_config(run_dir: Path) -> dict[str, Any] | None:
    """Hydra's saved config beside the run (``.hydra/config.yaml``), if the run has one."""
    config = run_dir / ".hydra" / "config.yaml"
    if not config.is_file():
        return None
    from omegaconf import OmegaConf

    try:
        loaded = OmegaConf.to_container(OmegaConf.load(config), resolve=False)  # data: nothing resolved
    except Exception as exc:  # noqa: BLE001 - a broken or hand-edited file: one line
        raise PgrcError(f"replay: cannot read {config} ({type(exc).__name__}: {exc})") from None
    return loaded if isinstance(loaded, dict) else None


def safe_name(name: str) -> str:
    """``name`` as one file-name component: anything but letters, digits, ``_ . + -`` becomes ``_``
    (so ``x/../../y`` cannot leave the directory), and no leading dot."""
    cleaned = re.sub(r"[^A-Za-z0-9_.+-]", "_", name).lstrip(".")
    return cleaned or "_"


def check_params(name: str, chain_names: Sequence[str], params: Mapping[str, Any], world: str,
                 registry: Any, extra_parameters: Mapping[str, Sequence[Mapping[str, Any]]] | None = None) -> None:
    """Every parameter of the groups ``chain_names`` read is in ``params``, a finite number, and
    inside its bounds (the registered group's, plus the run's ``extra_parameters``); parameters
    of those groups that the group does not define are refused too. One ``PgrcError`` line each."""
    bounds: dict[str, tuple[float, float]] = {}
    groups: list[str] = []
    for behavior in chain_names:
        for g in registry.behavior(behavior, world).groups:
            if g not in groups:
                groups.append(g)
    for g in groups:
        for p in registry.group(g, world).parameters:
            bounds[f"{g}.{p.name}"] = (float(p.low), float(p.high))
        for i, spec in enumerate((extra_parameters or {}).get(g) or []):
            try:
                bounds[f"{g}.{spec['name']}"] = (float(spec["low"]), float(spec["high"]))
            except (TypeError, KeyError, ValueError):
                raise PgrcError(f"replay: the run's extra_parameters.{g}[{i}]={spec!r} has no name, low and high") from None
    missing = [q for q in bounds if q not in params]
    if missing:
        raise PgrcError(f"replay: strategy {name!r}: results.json has no value for {', '.join(missing)} "
                        f"(read by its behaviors through groups {', '.join(groups)})")
    for q, value in params.items():
        group = q.partition(".")[0]
        if group not in groups:
            continue  # another strategy's group: no behavior of this chain reads it
        if q not in bounds:
            raise PgrcError(f"replay: strategy {name!r}: parameter {q} is not in group '{group}' "
                            f"(its parameters: {', '.join(k for k in bounds if k.startswith(group + '.'))})")
        low, high = bounds[q]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise PgrcError(f"replay: strategy {name!r}: parameter {q}={value!r} is not a finite number "
                            f"(its bounds: [{low:g}, {high:g}])")
        slack = 1e-9 * (high - low)
        if not low - slack <= value <= high + slack:
            raise PgrcError(f"replay: strategy {name!r}: parameter {q}={value!r} is outside its bounds "
                            f"[{low:g}, {high:g}]")


def run_experiment(
    scenario: Scenario, chain_names: Sequence[str], params: Mapping[str, float], seed: int, registry: Any
) -> Trace:
    """One recorded experiment of ``chain_names`` with ``params`` ({qualified name: value})."""
    from pgrc.params import split_groups

    chain = [registry.behavior(name, scenario.world)() for name in chain_names]
    return scenario.run(chain, split_groups(dict(params)), np.random.default_rng(seed), record=True)


def replay_trace(scenario: Scenario, chain_names: Sequence[str], trace: Trace, rec: Any) -> None:
    """Log a recorded trace into ``rec``: the static world once, then the rollout under
    ``world/rollouts/0/0`` with its phases; the chain and outcome go to ``learning/log``."""
    import rerun as rr

    if trace.frames is None:
        raise PgrcError("replay: the trace has no frames (run the scenario with record=True)")
    xml = scenario.scene_xml()
    world = WorldModel.from_xml(xml) if xml else None
    if world is not None:
        log_static_world(rec, world)
    log_rollout(rec, world, trace.frames, REPLAY_EVALUATION, REPLAY_REPEAT, trace.phases)
    rec.set_time(paths.EVALUATION, sequence=REPLAY_EVALUATION)
    status = trace.status + (f": {trace.error}" if trace.error else "")
    rec.log(paths.LOG, rr.TextLog(f"replay of {' -> '.join(chain_names)}, {trace.sim_time:.2f} s, {status}"))
    rec.reset_time()


def replay(
    run_dir_or_results_json: str | Path,
    strategy: str | None = None,
    seed: int = 0,
    mode: str = "save",
    out: str | Path | None = None,
    url: str | None = None,
    scenario: Scenario | None = None,
    params: Mapping[str, float] | None = None,
    registry: Any = None,
    plugins: Sequence[str] = (),
) -> Path | None:
    """Re-run ``strategy``'s best parameters (default: the run's best strategy) with ``seed`` and
    write the recording (``mode="save"``: to ``out``, default ``<run_dir>/replay-<strategy>-seed<seed>.rrd``,
    returned) or stream it (``spawn``/``connect``). ``scenario`` and ``params`` override what
    the run directory says; ``registry`` defaults to the installed plugins and the modules the
    caller names in ``plugins`` (never the modules the run file names)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PgrcError(f"replay: seed={seed!r} is invalid; give an integer >= 0")
    if out is not None and mode == "save":
        check_out(Path(out))  # before anything runs
    results = read_results(run_dir_or_results_json)
    from pgrc.runs.journal import verify_run

    verify_run(results.run_dir, results.raw)  # results.json from an edited run is not replayed
    name, chain_names, learned = results.strategy(strategy)
    if registry is None:
        from pgrc.evaluation.experiment import import_plugins
        from pgrc.plugins import load_registry

        missing = [m for m in results.plugins if m not in plugins]
        if missing:
            raise PgrcError(f"replay: the run imported the plugin modules {', '.join(missing)}; pgrc-replay imports "
                            f"nothing a run file names: pass --plugin {' --plugin '.join(missing)} if you trust them")
        try:
            registry = load_registry(import_plugins(list(plugins)))
        except PgrcError:
            raise
        except Exception as exc:  # a plugin module that raises or does not parse
            raise PgrcError(f"replay: the plugins {list(plugins)} failed to load: "
                            f"{type(exc).__name__}: {exc}") from None
    world = scenario.world if scenario is not None else registry.scenario(results.scenario).world
    values = params if params is not None else learned
    check_params(name, chain_names, values, world, registry, results.extra_parameters)
    if scenario is None:
        scenario = registry.scenario(results.scenario)(**results.scenario_options)
    trace = run_experiment(scenario, chain_names, values, seed, registry)
    if trace.frames is None:
        raise PgrcError(f"replay: scenario '{results.scenario}' recorded no frames; nothing to show in Rerun")
    if out is not None:
        path = Path(out)
    else:
        path = results.run_dir / f"replay-{safe_name(name)}-seed{seed}.rrd"
        if path.resolve().parent != results.run_dir.resolve():  # safe_name makes this unreachable
            raise PgrcError(f"replay: strategy name {name!r} would write outside {results.run_dir}")
    rec = open_recording(f"pgrc-replay-{results.scenario}-{safe_name(name)}-seed{seed}", mode, path=path, url=url,
                         blueprint=default_blueprint(), name=f"pgrc replay {name} seed {seed}")
    try:
        replay_trace(scenario, chain_names, trace, rec)
    finally:
        close_recording(rec)
    return path if mode == "save" else None


def check_out(path: Path) -> None:
    """``--out``: a new Rerun recording, never a file of a run (results.json, the journal, the run's
    own recording ``pgrc.rrd``...) nor a link (Rerun opens the file itself)."""
    from pgrc.runs import runfiles

    if path.suffix != ".rrd":
        raise PgrcError(f"replay: --out {path}: a recording is a .rrd file; give a path ending in .rrd")
    if re.fullmatch(r"pgrc(\.part\d+)?\.rrd", path.name) and os.path.lexists(path):
        raise PgrcError(f"replay: --out {path}: is a run's own recording; give a new .rrd path")
    if path.is_dir():
        raise PgrcError(f"replay: --out {path}: is a directory; give a .rrd file path")
    runfiles.refuse_link(path)


def main(argv: Sequence[str] | None = None) -> None:
    """``pgrc-replay RUN_DIR [--strategy S] [--seed N] [--mode save|spawn|connect]``."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(
        prog="pgrc-replay",
        description="Re-run a strategy's best parameters from a pgrc run directory and record it for Rerun.",
    )
    ap.add_argument("run", help="a run directory (or its results.json)")
    ap.add_argument("--strategy", default=None, help="strategy name (default: the run's best)")
    ap.add_argument("--seed", type=int, default=0, help="experiment seed (default 0)")
    ap.add_argument("--mode", choices=("save", "spawn", "connect"), default="save")
    ap.add_argument("--out", default=None, help="save: the .rrd path (default RUN/replay-<strategy>-seed<seed>.rrd)")
    ap.add_argument("--url", default=None, help="connect: the viewer's gRPC url")
    ap.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                    help="a plugin module to import (the run's own, if it used any: replay imports none by itself)")
    args = ap.parse_args(argv)
    if args.seed < 0:
        print(f"pgrc-replay: error: --seed {args.seed} is invalid; give an integer >= 0", file=sys.stderr)
        raise SystemExit(2)
    try:
        path = replay(args.run, args.strategy, args.seed, args.mode, args.out, args.url, plugins=args.plugin)
    except PgrcError as exc:
        print(f"pgrc-replay: error: {exc}", file=sys.stderr)
        raise SystemExit(2)
    if path is not None:
        print(f"wrote {path}\nopen it with: rerun {path}")
