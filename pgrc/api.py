"""The Python API: build a learner from plain objects, run it, get the result.

    from pgrc.api import run
    from pgrc.config import RunConfig
    results = run(RunConfig(strategies={"S1": ["fast_approach", "rotational_carry", "head_straight_kick"]}), "out")

A ``RunConfig`` built in Python holds what it is given: a world's defaults (``Scenario.defaults``:
its terms' weights, its extra parameters), which ``scenario=NAME`` brings on the command line,
are added with ``pgrc.options.world_defaults(ScenarioClass)``.

``results`` is the content of ``results.json``; the run directory also holds the journal and
``run.json`` (the config and provenance). A directory that already holds a run is refused;
``run(..., resume=True)`` continues it instead (docs/resume.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from pgrc.config import RunConfig
from pgrc.errors import ConfigError
from pgrc.evaluation.experiment import import_plugins
from pgrc.learning.learner import Learner
from pgrc.learning.planning import Plan, make_plan
from pgrc.plugins import Registry, load_registry
from pgrc.runs.sinks import Sink


def build_sinks(cfg: RunConfig, registry: Registry, run_dir: Path, state: Any = None) -> list[Sink]:
    """The sinks named in ``cfg.sinks``, in order, each built as ``factory(run_dir, **options)``.

    Options: the sink's own top-level group when its factory names one (``config_group``: the
    Rerun sink's ``rerun``, where ``rerun.mode=off`` builds none), ``progress`` for the
    progress display's ``enabled``, ``sink_options.<name>`` for any sink (checked against the
    factory's ``Options`` dataclass when it has one). ``state`` (``pgrc.runs.resume.RunState``): what each
    factory's ``from_run(state)`` takes from it (the journal appends to a resumed run's files, a
    recording goes on in a further part: docs/resume.md)."""
    from pgrc.options import build, options_of, sink_values

    sinks: list[Sink] = []
    for name in cfg.sinks:
        factory = registry.sinks.get(name, hint=" (is its plugin installed?)")
        key, values = sink_values(cfg, name, factory)  # rerun.KEY for a sink with a group of its own
        if name == "progress":
            values.setdefault("enabled", cfg.progress)
        opts = options_of(factory)
        if opts is not None:
            import dataclasses

            values = dataclasses.asdict(build(key, opts, values))
        from_run = getattr(factory, "from_run", None)
        if state is not None and from_run is not None:
            values.update(from_run(state))
        try:
            sink = factory(run_dir, **values)
        except TypeError as exc:
            raise ConfigError(f"{key}: sink '{name}' does not take these options ({exc})") from None
        if sink is not None:
            sinks.append(sink)
    return sinks


def run(cfg: RunConfig, run_dir: str | Path, registry: Registry | None = None,
        extra_sinks: Iterable[Sink] = (), extra_plugins: Iterable[object] = (), resume: bool = False,
        plan: Plan | None = None) -> dict[str, Any]:
    """Discover plugins, plan ``cfg`` (every check), learn, write the run directory; return the results.

    ``registry`` and ``plan``: what a caller has built already (the ``pgrc`` command checks its
    input before the run directory exists, and hands both on: one registry, one validation, one
    plan per run). ``resume=True`` continues the run ``run_dir`` holds (its journal is replayed,
    docs/resume.md). SIGINT and SIGTERM stop the run with ``results.json`` status ``interrupted``
    (raising ``KeyboardInterrupt``)."""
    from pgrc.runs import interrupt
    from pgrc.runs import resume as resuming

    if registry is None:
        registry = load_registry(list(import_plugins(cfg.plugins)) + list(extra_plugins))
    if plan is None:
        plan = make_plan(cfg, registry)  # validates cfg first
    run_dir = Path(run_dir)
    state = resuming.prepare(cfg, run_dir, resume)  # claims the directory (its lock) or refuses it
    try:
        learner = Learner(cfg, registry, run_dir, build_sinks(cfg, registry, run_dir, state) + list(extra_sinks),
                          plan=plan)
        learner.held = (state.evaluations, state.iterations)  # re-sent to the sinks marked replayed
        learner.evaluator = resuming.ReplayEvaluator(
            learner.evaluator, state.records, cfg.faults.failure_penalty,
            {"run_dir": run_dir, "strategies": dict(learner.strategies), "registry": registry})
        resuming.write_snapshot(cfg, state)
        with interrupt.handlers():
            return learner.run()
    finally:
        state.release()  # the lock this call took (the pgrc command holds its own until it exits)


def run_from_config(cfg: Any, run_dir: str | Path) -> dict[str, Any]:
    """Run from a composed Hydra/OmegaConf config (``conf/``)."""

    return run(to_run_config(cfg), run_dir)


def to_run_config(cfg: Any) -> RunConfig:
    """A composed Hydra/OmegaConf config (``conf/``) as a ``RunConfig``."""
    from omegaconf import OmegaConf

    obj = OmegaConf.to_object(cfg)
    if not isinstance(obj, RunConfig):
        obj = RunConfig(**obj)
    return obj
