"""Read config presets shipped in ``conf/`` from Python (the Hydra files stay the one source)."""

from __future__ import annotations

from importlib import resources

from pgrc.errors import ConfigError


def strategies(name: str = "paper") -> dict[str, list[str]]:
    """The strategy set ``conf/strategies/<name>.yaml``: {strategy: [behavior, ...]}."""
    from omegaconf import OmegaConf

    folder = resources.files("pgrc_conf") / "strategies"
    path = folder / f"{name}.yaml"
    if not path.is_file():
        known = sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))
        raise ConfigError(f"unknown strategies '{name}'; known: {', '.join(known)}")
    return {k: list(v) for k, v in OmegaConf.to_container(OmegaConf.load(str(path))).items()}


def strategy_behaviors(world: str, name: str = "paper", registry=None) -> dict[str, tuple[type, ...]]:
    """The strategy set ``name`` as behavior classes of ``world``, from the installed plugins."""
    from pgrc.plugins import load_registry

    registry = registry if registry is not None else load_registry()
    return {s: tuple(registry.behavior(b, world) for b in chain) for s, chain in strategies(name).items()}
