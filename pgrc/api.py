"""The Python API: build a learner from plain objects, run it, get the result.

    from pgrc.api import run
    from pgrc.config import RunConfig
    results = run(RunConfig(strategies={"S1": ["fast_approach", "rotational_carry", "head_straight_kick"]}), "out")

``results`` is the content of ``results.json``; the run directory also holds the journal and
``run.json`` (the config and provenance). A directory that already holds a run is refused;
``run(..., resume=True)`` continues it instead (docs/resume.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from .config import RunConfig, validate
from .experiment import import_plugins
from .learner import Learner
from .plugins import Registry, load_registry
from .sinks import Sink


def build_sinks(cfg: RunConfig, registry: Registry, run_dir: Path, state: Any = None) -> list[Sink]:
    """The journal and the learning-curve plot always; the progress display if ``cfg.progress``;
    Rerun unless ``rerun.mode=off``. ``state`` (``pgrc.resume.RunState``): a resumed run's journal
    appends, its Rerun recording is a further part."""
    journal = registry.sinks.get("journal")
    if state is not None:
        sinks: list[Sink] = [journal(run_dir, resume=state.resume, provenance=state.results_provenance())]
    else:
        sinks = [journal(run_dir)]
    sinks.append(registry.sinks.get("plots")(run_dir))
    replayed = {"replayed": state.evaluations} if state is not None and state.resume else {}
    sinks.append(registry.sinks.get("progress")(run_dir, enabled=cfg.progress, **replayed))
    if cfg.rerun.mode != "off":
        factory = registry.sinks.get("rerun", hint=" (install the rerun sink plugin)")
        extra = {"file": state.rerun_file()} if state is not None and state.resume else {}
        sinks.append(factory(run_dir, mode=cfg.rerun.mode, rollouts=cfg.rerun.rollouts, url=cfg.rerun.url, **extra))
    return sinks


def run(cfg: RunConfig, run_dir: str | Path, registry: Registry | None = None,
        extra_sinks: Iterable[Sink] = (), extra_plugins: Iterable[object] = (), resume: bool = False) -> dict[str, Any]:
    """Validate ``cfg``, discover plugins, learn, write the run directory; return the results.

    ``resume=True`` continues the run ``run_dir`` holds (its journal is replayed, docs/resume.md).
    SIGINT and SIGTERM stop the run with ``results.json`` status ``interrupted`` (raising
    ``KeyboardInterrupt``)."""
    from . import interrupt, resume as resuming

    validate(cfg)
    run_dir = Path(run_dir)
    state = resuming.prepare(cfg, run_dir, resume)  # refuses a used directory; writes nothing
    if registry is None:
        registry = load_registry(list(import_plugins(cfg.plugins)) + list(extra_plugins))
    learner = Learner(cfg, registry, run_dir, build_sinks(cfg, registry, run_dir, state) + list(extra_sinks))
    learner.evaluator = resuming.ReplayEvaluator(
        learner.evaluator, state.records, cfg.faults.failure_penalty,
        {"run_dir": run_dir, "strategies": dict(cfg.strategies), "registry": registry})
    resuming.write_snapshot(cfg, state)
    with interrupt.handlers():
        return learner.run()


def run_from_config(cfg: Any, run_dir: str | Path) -> dict[str, Any]:
    """Run from a composed Hydra/OmegaConf config (``conf/``)."""
    from omegaconf import OmegaConf

    obj = OmegaConf.to_object(cfg)
    if not isinstance(obj, RunConfig):
        obj = RunConfig(**obj)
    return run(obj, run_dir)
