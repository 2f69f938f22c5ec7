"""The Python API: build a learner from plain objects, run it, get the result.

    from pgrc.api import run
    from pgrc.config import RunConfig
    results = run(RunConfig(strategies={"S1": ["fast_approach", "rotational_carry", "head_straight_kick"]}), "out")

``results`` is the content of ``results.json``; the run directory also holds the journal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from .config import RunConfig, validate
from .experiment import import_plugins
from .learner import Learner
from .plugins import Registry, load_registry
from .sinks import Sink


def build_sinks(cfg: RunConfig, registry: Registry, run_dir: Path) -> list[Sink]:
    """The journal and the learning-curve plot always; the progress display if ``cfg.progress``;
    Rerun unless ``rerun.mode=off``."""
    sinks: list[Sink] = [registry.sinks.get("journal")(run_dir), registry.sinks.get("plots")(run_dir)]
    sinks.append(registry.sinks.get("progress")(run_dir, enabled=cfg.progress))
    if cfg.rerun.mode != "off":
        factory = registry.sinks.get("rerun", hint=" (install the rerun sink plugin)")
        sinks.append(factory(run_dir, mode=cfg.rerun.mode, rollouts=cfg.rerun.rollouts, url=cfg.rerun.url))
    return sinks


def run(cfg: RunConfig, run_dir: str | Path, registry: Registry | None = None,
        extra_sinks: Iterable[Sink] = (), extra_plugins: Iterable[object] = ()) -> dict[str, Any]:
    """Validate ``cfg``, discover plugins, learn, write the run directory; return the results."""
    validate(cfg)
    run_dir = Path(run_dir)
    if registry is None:
        registry = load_registry(list(import_plugins(cfg.plugins)) + list(extra_plugins))
    learner = Learner(cfg, registry, run_dir, build_sinks(cfg, registry, run_dir) + list(extra_sinks))
    return learner.run()


def run_from_config(cfg: Any, run_dir: str | Path) -> dict[str, Any]:
    """Run from a composed Hydra/OmegaConf config (``conf/``)."""
    from omegaconf import OmegaConf

    obj = OmegaConf.to_object(cfg)
    if not isinstance(obj, RunConfig):
        obj = RunConfig(**obj)
    return run(obj, run_dir)
