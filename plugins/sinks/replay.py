"""Replay a learned strategy into Rerun: re-run its best parameters with ``record=True``.

``replay(run_dir, strategy, seed)`` reads the run's ``results.json`` (the strategy's ``behaviors``
and ``params``) and its scenario (name from ``results["scenario"]``, options from
``results["config"]["scenario"]`` if present, else Hydra's ``.hydra/config.yaml`` beside it),
runs one experiment and writes ``replay-<strategy>-seed<seed>.rrd`` in the run directory (or
shows it in a viewer). The pieces are plain functions: ``read_results``, ``run_experiment``
and ``replay_trace(scenario, chain_names, trace, rec)``, which logs a trace into any recording.
"""

from __future__ import annotations

import json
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

    def strategy(self, name: str | None) -> tuple[str, list[str], dict[str, float]]:
        """(name, behavior chain, parameters) of ``name``, or of the best strategy when None."""
        name = name or self.best
        if name not in self.strategies:
            raise PgrcError(f"replay: unknown strategy {name!r}; known: {', '.join(sorted(self.strategies))}")
        entry = self.strategies[name]
        if not entry.get("params"):
            raise PgrcError(f"replay: strategy {name!r} has no learned parameters in results.json")
        return name, list(entry["behaviors"]), dict(entry["params"])


def read_results(run_dir_or_results_json: str | Path) -> RunResults:
    """Read ``results.json`` (given directly or inside a run directory) and the scenario's options."""
    path = Path(run_dir_or_results_json)
    results_path = path / "results.json" if path.is_dir() else path
    if not results_path.is_file():
        raise PgrcError(f"replay: no results.json at {results_path}")
    results = json.loads(results_path.read_text(encoding="utf-8"))
    run_dir = results_path.parent
    config = (results.get("config") or {}).get("scenario") or _hydra_scenario(run_dir) or {}
    scenario = results.get("scenario")
    if isinstance(scenario, Mapping):
        config, scenario = scenario, scenario.get("name")
    scenario = scenario or config.get("name")
    if not scenario:
        raise PgrcError(f"replay: {results_path} names no scenario")
    return RunResults(
        run_dir=run_dir,
        scenario=str(scenario),
        scenario_options=dict(config.get("options") or {}),
        strategies=dict(results.get("strategies") or {}),
        best=(results.get("best") or {}).get("strategy"),
        raw=results,
    )


def _hydra_scenario(run_dir: Path) -> dict[str, Any] | None:
    """The ``scenario`` section of Hydra's saved config, if the run has one."""
    config = run_dir / ".hydra" / "config.yaml"
    if not config.is_file():
        return None
    from omegaconf import OmegaConf

    section = OmegaConf.load(config).get("scenario")
    return OmegaConf.to_container(section, resolve=True) if section is not None else None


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
) -> Path | None:
    """Re-run ``strategy``'s best parameters (default: the run's best strategy) with ``seed`` and
    write the recording (``mode="save"``: to ``out``, default ``<run_dir>/replay-<strategy>-seed<seed>.rrd``,
    returned) or stream it (``spawn``/``connect``). ``scenario`` and ``params`` override what
    the run directory says; ``registry`` defaults to the installed plugins."""
    results = read_results(run_dir_or_results_json)
    name, chain_names, learned = results.strategy(strategy)
    if registry is None:
        from pgrc.plugins import load_registry

        registry = load_registry()
    if scenario is None:
        scenario = registry.scenario(results.scenario)(**results.scenario_options)
    trace = run_experiment(scenario, chain_names, params if params is not None else learned, seed, registry)
    if trace.frames is None:
        raise PgrcError(f"replay: scenario '{results.scenario}' recorded no frames; nothing to show in Rerun")
    path = Path(out) if out is not None else results.run_dir / f"replay-{name}-seed{seed}.rrd"
    rec = open_recording(f"pgrc-replay-{results.scenario}-{name}-seed{seed}", mode, path=path, url=url,
                         blueprint=default_blueprint(), name=f"pgrc replay {name} seed {seed}")
    try:
        replay_trace(scenario, chain_names, trace, rec)
    finally:
        close_recording(rec)
    return path if mode == "save" else None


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
    args = ap.parse_args(argv)
    try:
        path = replay(args.run, args.strategy, args.seed, args.mode, args.out, args.url)
    except PgrcError as exc:
        print(f"pgrc-replay: error: {exc}", file=sys.stderr)
        raise SystemExit(2)
    if path is not None:
        print(f"wrote {path}\nopen it with: rerun {path}")
