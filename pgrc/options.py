"""Options owned by plugins: each optimizer, evaluator, scenario and sink declares its keys.

A plugin class (or sink factory) may carry ``Options``, a dataclass with a default for every
field whose ``__post_init__`` refuses absurd values with a ``ConfigError``. pgrc uses it twice:

* ``register_schemas(registry)`` puts it in Hydra's ConfigStore as the config-group option of the
  plugin (``algorithm/<name>``, ``evaluator/<name>``, ``scenario/<name>``, ``rerun/rerun_schema``),
  so ``pgrc algorithm=cmaes algorithm.sigma0=0.2`` works without a yaml file, and a misspelled
  key — with or without ``+`` — fails at composition;
* ``build(key, Options, section)`` turns a config section into the dataclass (from the Python API
  too), with one line naming the unknown key and the valid ones.

The defaults live only in the dataclass; yaml files in ``conf/`` are presets that extend it.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from .errors import ConfigError, PgrcError


def options_of(thing: Any) -> type | None:
    """The ``Options`` dataclass of a plugin class or factory, or None."""
    opts = getattr(thing, "Options", None)
    return opts if isinstance(opts, type) and dataclasses.is_dataclass(opts) else None


def valid_keys(opts: type | None) -> list[str]:
    return [f.name for f in dataclasses.fields(opts)] if opts is not None else []


def build(key: str, opts: type | None, values: Mapping[str, Any]) -> Any:
    """``opts(**values)``, with unknown keys and bad values as one ``ConfigError`` line."""
    values = dict(values)
    if opts is None:
        if values:
            raise ConfigError(f"unknown key '{key}.{sorted(values)[0]}'; this plugin takes no options")
        return None
    valid = valid_keys(opts)
    unknown = sorted(set(values) - set(valid))
    if unknown:
        raise ConfigError(f"unknown key '{key}.{unknown[0]}'; valid keys of {key}: {', '.join(valid) or '(none)'}")
    try:
        return opts(**values)
    except PgrcError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key}: {exc}") from None


def split(key: str, value: Any) -> tuple[str, dict[str, Any]]:
    """``{name, **options}`` → (name, options)."""
    from .config import section

    s = section(value, key)
    name = s.pop("name", None)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{key}.name={name!r} is invalid; name a registered plugin")
    return name, s


def _named(opts: type | None, name: str, extra: list[tuple] = ()) -> type:
    """A dataclass for Hydra: the plugin's options plus its ``name`` (and ``extra`` fields)."""
    bases = (opts,) if opts is not None else ()
    fields = [("name", str, dataclasses.field(default=name))] + list(extra)
    return dataclasses.make_dataclass(f"{(opts or object).__name__}_{name}", fields, bases=bases)


def world_defaults(scenario_cls: Any) -> dict[str, Any]:
    """The run-config keys a scenario's world brings (``Scenario.defaults``), checked to be keys
    a world may set: ``fitness`` (its ``weights``) and ``extra_parameters``."""
    import copy

    from .errors import PluginError

    defaults = copy.deepcopy(dict(getattr(scenario_cls, "defaults", None) or {}))
    allowed = {"fitness": {"weights"}, "extra_parameters": None}
    for key, value in defaults.items():
        if key not in allowed or (allowed[key] is not None and not set(value or {}) <= allowed[key]):
            raise PluginError(f"scenario '{scenario_cls.name}': defaults.{key} is not a key a world may set; "
                              "valid: fitness.weights, extra_parameters")
    return defaults


def register_schemas(registry: Any) -> None:
    """Store every plugin's options in Hydra's ConfigStore as its config-group option."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    # a plugin without Options keeps a free-form section (and its own yaml file, if any)
    for group, kind in (("algorithm", registry.optimizers), ("evaluator", registry.evaluators)):
        for _, name, cls, _ in kind.items():
            if options_of(cls) is not None:
                cs.store(group=group, name=name, node=_named(options_of(cls), name))
    for _, name, cls, _ in registry.scenarios.items():
        opts = options_of(cls)
        if opts is None:
            continue
        section = _named(None, name, [("options", opts, dataclasses.field(default_factory=opts))])
        # at the top level: `scenario=NAME` also brings its world's defaults (Scenario.defaults:
        # the fitness weights of its terms, its extra parameters), replaced with the scenario
        cs.store(group="scenario", name=name, package="_global_",
                 node={"scenario": section, **world_defaults(cls)})
    for _, name, factory, _ in registry.sinks.items():
        opts = options_of(factory)
        if opts is not None and name == "rerun":
            cs.store(name="rerun_schema", node=opts)  # the presets in conf/rerun/ extend it
    for _, name, chain, _ in registry.strategies.items():
        # a plugin's strategy is a config option of its own: strategies=NAME, or strategies=[paper,NAME]
        cs.store(group="strategies", name=name, node={name: list(chain)})
