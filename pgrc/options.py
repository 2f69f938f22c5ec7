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

A field may carry its meaning and its bounds as metadata, declared with ``option(default,
meaning, low=..., high=..., choices=..., integer=..., none=..., inf=...)``; ``check_fields(obj,
prefix)`` (from ``__post_init__``) refuses a value outside them with the one-line ``ConfigError``
``<prefix>.<key>=<value!r> is invalid; <what is valid> (<meaning>; default <d>)``, and
``pgrc-plugins --options`` prints them. A plain field (a trailing comment, a hand-written check in
``__post_init__``) keeps working: ``check_fields`` skips what declares nothing.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Any, Mapping, Optional, Sequence

from pgrc.errors import ConfigError, PgrcError

#: the key of an option's ``Spec`` in its dataclass field's metadata
META = "pgrc.option"


@dataclasses.dataclass(frozen=True)
class Spec:
    """What one option means and which values it takes (a dataclass field's ``metadata[META]``).

    ``kind`` is ``number`` (``low``/``high``, each closed unless ``low_open``/``high_open``;
    ``integer``: an ``int``, never a bool; nan is refused, and +inf unless ``inf`` says what it
    means), ``choice`` (one of ``choices``), ``bool`` (True or False, never 0/1/"yes") or ``text``
    (a non-empty string), or ``any`` (not checked: a meaning only). ``none`` says what null means (None is refused without it). ``valid``
    replaces the generated phrase of what is valid where a plainer one exists. ``unit`` is the
    value's unit (m, rad, s; empty for none), said after the range (a measurement's: ``measurement``)."""

    meaning: str = ""
    kind: str = "number"
    low: Optional[float] = None
    high: Optional[float] = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False
    choices: Optional[tuple] = None
    none: Optional[str] = None
    inf: Optional[str] = None
    valid: Optional[str] = None
    unit: str = ""

    def accepts(self, value: Any) -> bool:
        if self.kind == "any":
            return True
        if value is None:
            return self.none is not None
        if self.kind == "choice":
            return isinstance(value, str) and value in self.choices
        if self.kind == "bool":
            return isinstance(value, bool)
        if self.kind == "text":
            return isinstance(value, str) and value != ""
        if isinstance(value, bool) or not isinstance(value, int if self.integer else numbers.Real):
            return False
        if math.isnan(value):
            return False
        if value == math.inf and self.inf is not None:
            return True
        if math.isinf(value):
            return False
        if self.low is not None and not (value > self.low if self.low_open else value >= self.low):
            return False
        return self.high is None or (value < self.high if self.high_open else value <= self.high)

    def range(self) -> str:
        """The valid values in a few words: ``in (0, 1]``, ``an integer ≥ 2``, ``one of: a, b``, ..."""
        if self.kind == "choice":
            return ", ".join(map(str, self.choices))
        if self.kind == "bool":
            return "true or false"
        if self.kind == "text":
            return "a non-empty string"
        if self.kind == "any":
            return "any"
        noun = "an integer " if self.integer else ""
        if self.low is not None and self.high is not None:
            span = f"{'(' if self.low_open else '['}{fmt(self.low)}, {fmt(self.high)}{')' if self.high_open else ']'}"
            words = f"{noun}in {span}"
        elif self.low is not None:
            words = f"{noun}{'>' if self.low_open else '≥'} {fmt(self.low)}"
        elif self.high is not None:
            words = f"{noun}{'<' if self.high_open else '≤'} {fmt(self.high)}"
        else:
            words = noun.strip() or "a finite number"
        return words

    def phrase(self, wording: str = "must") -> str:
        """What is valid, as the one-line error says it: ``must be in (0, 1]``, ``valid: a, b``,
        ``must be true or false``; ``wording="valid"``: ``valid: a number in [0, 1]`` (a world's)."""
        if self.valid is not None:
            return self.valid
        if self.kind == "choice":
            return f"valid: {self.range()}"
        words = self.range()
        if wording == "valid" and self.kind == "number" and not self.integer and not words.startswith("a "):
            words = f"a number {words}"
        if self.inf is not None:
            words += f"{',' if self.none is not None else ' or'} inf ({self.inf})"
        if self.none is not None:
            words += f" or null ({self.none})"
        return f"valid: {words}" if wording == "valid" else f"must be {words}"


def fmt(value: Any) -> str:
    """A value as the config spells it: null, true, 0.5, 3 (an integral float without its .0), inf."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isfinite(value) and value == int(value) and abs(value) < 1e16:
            return str(int(value))
        return f"{value:g}"
    return str(value)


def option(default: Any, meaning: str, *, low: Optional[float] = None, high: Optional[float] = None,
           low_open: bool = False, high_open: bool = False, integer: bool = False,
           choices: Optional[Sequence[str]] = None, none: Optional[str] = None, inf: Optional[str] = None,
           text: bool = False, free: bool = False, valid: Optional[str] = None) -> Any:
    """A dataclass field with its default, its meaning and its bounds (``Spec``), e.g.

    ``eta: float = option(3.0, "η, the step in units of ε (paper 3)", low=0, high=100, low_open=True)``.

    The kind follows the default: a bool is a ``bool`` option, ``choices`` make a ``choice``, a
    string (or ``text=True``) a ``text``; anything else is a number. ``free=True``: a meaning, no check."""
    if free:
        kind = "any"
    elif choices is not None:
        kind = "choice"
    elif isinstance(default, bool):
        kind = "bool"
    elif text or isinstance(default, str):
        kind = "text"
    else:
        kind = "number"
    spec = Spec(meaning=meaning, kind=kind, low=low, high=high, low_open=low_open, high_open=high_open,
                integer=integer, choices=tuple(choices) if choices is not None else None, none=none, inf=inf,
                valid=valid)
    if not spec.accepts(default):
        raise ValueError(f"option default {default!r} is outside its own range ({spec.phrase()})")
    return dataclasses.field(default=default, metadata={META: spec})


def measurement(unit: str, meaning: str, *, low: Optional[float] = None, high: Optional[float] = None,
                low_open: bool = False, high_open: bool = False, boolean: bool = False) -> Spec:
    """What a fitness term reads of a phase's data, declared in its ``measurements`` (``pgrc.world.FitnessTerm``):
    the unit (``"m"``, ``"rad"``, ``"s"``, ``""`` for none), the meaning and the valid values — a finite
    number in ``[low, high]`` (each end closed unless ``low_open``/``high_open``), or with
    ``boolean=True`` true or false. Answers scored outside the simulator are checked against it
    (``pgrc.evaluation.answers.check_answer``), and ``pgrc-ask`` lists it, e.g.

    ``"roll_std": measurement("rad", "σ of the trunk's roll over the phase", low=0, high=math.pi)``."""
    if boolean:
        return Spec(meaning=meaning, kind="bool", unit=unit)
    for end in (low, high):
        if end is not None and (isinstance(end, bool) or not isinstance(end, numbers.Real) or not math.isfinite(end)):
            raise ValueError(f"measurement bound {end!r} must be a finite number")
    return Spec(meaning=meaning, kind="number", low=low, high=high, low_open=low_open, high_open=high_open, unit=unit)


def spec_of(cls: type, name: str) -> Spec | None:
    """The ``Spec`` of field ``name`` of dataclass ``cls``: its own, else a base class's (a subclass
    that only changes a default, ``x: float = 0.2``, keeps its base's meaning and bounds)."""
    for klass in getattr(cls, "__mro__", ()):
        f = getattr(klass, "__dataclass_fields__", {}).get(name)
        if f is not None and META in f.metadata:
            return f.metadata[META]
    return None


def check_fields(obj: Any, prefix: str, wording: str = "must") -> None:
    """Refuse the first field of dataclass instance ``obj`` whose value its ``Spec`` does not accept:
    ``ConfigError("<prefix>.<key>=<value!r> is invalid; <what is valid> (<meaning>; default <d>)")``.
    Fields without a ``Spec`` are not looked at (their own ``__post_init__`` checks them)."""
    cls = type(obj)
    for f in dataclasses.fields(cls):
        spec = spec_of(cls, f.name)
        value = getattr(obj, f.name)
        if spec is None or spec.accepts(value):
            continue
        raise ConfigError(f"{prefix}.{f.name}={value!r} is invalid; {spec.phrase(wording)}{_about(spec, f)}")


def _about(spec: Spec, f: dataclasses.Field) -> str:
    parts = [spec.meaning] if spec.meaning else []
    if f.default is not dataclasses.MISSING:
        parts.append(f"default {fmt(f.default)}")
    return f" ({'; '.join(parts)})" if parts else ""


def describe(opts: type | None) -> list[dict[str, Any]]:
    """Every field of an ``Options`` dataclass as ``{key, default, meaning, valid}`` (meaning and
    valid empty for a field that declares no ``Spec``), for ``pgrc-plugins``."""
    if opts is None:
        return []
    out = []
    for f in dataclasses.fields(opts):
        spec = spec_of(opts, f.name)
        default = (f.default if f.default is not dataclasses.MISSING else
                   f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
        valid = ""
        if spec is not None:
            # the bounds themselves; a text option's own phrase, where it has one
            valid = spec.valid if spec.kind == "text" and spec.valid is not None else spec.range()
            valid = valid[3:] if valid.startswith("in ") else valid  # "(0, 1]", not "in (0, 1]"
            if spec.kind == "choice":
                valid = f"one of: {valid}"
            if spec.inf is not None:
                valid += f"; inf: {spec.inf}"
            if spec.none is not None:
                valid = f"null: {spec.none}" if spec.kind == "any" else f"{valid}; null: {spec.none}"
        out.append({"key": f.name, "default": default, "meaning": spec.meaning if spec else "", "valid": valid})
    return out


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


#: the run-config keys a world may not set in ``Scenario.defaults``: its own section is its Options
WORLD_FORBIDS = ("scenario", "plugins")


def world_defaults(scenario_cls: Any, registry: Any = None) -> dict[str, Any]:
    """The run-config keys a scenario's world brings (``Scenario.defaults``), checked to be keys
    a world may set: any top-level key of ``pgrc.config.RunConfig`` but ``scenario`` and ``plugins``
    (e.g. ``strategies``, ``fitness`` with its ``weights``, ``extra_parameters``, ``repeats``,
    ``common_random_numbers``). ``strategies`` is returned as ``{name: [behavior, ...]}``; the world
    may give it so, or as the name of a strategy set (``conf/strategies/NAME.yaml``, e.g. ``paper``)
    or of a strategy a plugin registers (with ``registry``). Anything else is a ``PluginError`` in
    one line naming the scenario and the key."""
    import copy

    from pgrc.config import RunConfig
    from pgrc.errors import PluginError

    raw = getattr(scenario_cls, "defaults", None) or {}
    who = f"scenario '{getattr(scenario_cls, 'name', scenario_cls)}'"
    if not isinstance(raw, Mapping):
        raise PluginError(f"{who}: defaults={raw!r} is invalid; give a dict of run-config keys, "
                          "e.g. {'strategies': {'T1': ['reach']}, 'fitness': {'weights': {'reach': 1.0}}}")
    defaults = copy.deepcopy(dict(raw))
    allowed = [f.name for f in dataclasses.fields(RunConfig) if f.name not in WORLD_FORBIDS]
    for key in defaults:
        if key not in allowed:
            raise PluginError(f"{who}: defaults.{key} is not a key a world may set; valid: {', '.join(allowed)}")
    if "strategies" in defaults:
        defaults["strategies"] = _world_strategies(who, defaults["strategies"], registry)
    return defaults


def _world_strategies(who: str, value: Any, registry: Any) -> dict[str, list[str]]:
    """A world's default strategies as ``{name: [behavior, ...]}`` (see ``world_defaults``)."""
    from pgrc.errors import PluginError

    if isinstance(value, str):
        if registry is not None and value in registry.strategies.names():
            return {value: list(registry.strategies.get(value))}
        from pgrc import presets

        try:
            return presets.strategies(value)
        except ConfigError as exc:
            raise PluginError(f"{who}: defaults.strategies={value!r} names no strategy set ({exc}); give a set's "
                              "name or {NAME: [behavior, ...]}") from None
    if (isinstance(value, Mapping) and value and all(isinstance(k, str) for k in value)
            and all(isinstance(c, (list, tuple)) and c and all(isinstance(b, str) for b in c) for c in value.values())):
        return {k: list(c) for k, c in value.items()}
    raise PluginError(f"{who}: defaults.strategies={value!r} is invalid; give {{NAME: [behavior, ...]}} or the "
                      "name of a strategy set (conf/strategies/NAME.yaml, e.g. 'paper') or of a registered strategy")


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
        defaults = world_defaults(cls, registry)
        # the world's strategies (none: {}) are the strategies group's option of the scenario's name,
        # which conf/config.yaml picks by default (`strategies: ${scenario}`): strategies=NAME
        # replaces them, '+strategies.S6=[...]' adds to them
        if name in registry.strategies.names():
            from pgrc.errors import PluginError

            raise PluginError(f"scenario '{name}' and a registered strategy share the name '{name}' (the "
                              "strategies option of a world's default strategies): rename one")
        cs.store(group="strategies", name=name, node=defaults.pop("strategies", {}))
        if opts is None:
            continue
        section = _named(None, name, [("options", opts, dataclasses.field(default_factory=opts))])
        # at the top level: `scenario=NAME` also brings its world's other defaults (Scenario.defaults:
        # the fitness weights of its terms, its extra parameters, ...), replaced with the scenario
        cs.store(group="scenario", name=name, package="_global_", node={"scenario": section, **defaults})
    for _, name, factory, _ in registry.sinks.items():
        opts = options_of(factory)
        group = sink_group(factory)
        if opts is not None and group:
            cs.store(name=f"{group}_schema", node=opts)  # the presets in conf/<group>/ extend it
    for _, name, chain, _ in registry.strategies.items():
        # a plugin's strategy is a config option of its own: strategies=NAME, or strategies=[paper,NAME]
        cs.store(group="strategies", name=name, node={name: list(chain)})


def section(value: Any, key: str) -> dict[str, Any]:
    """A plugin section (dict, dataclass instance or OmegaConf node) as a plain dict."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)  # nested Options (scenario.options) become dicts too
    if isinstance(value, dict):
        return dict(value)
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(value, DictConfig):
            return section(OmegaConf.to_object(value), key)
    except ImportError:  # pragma: no cover
        pass
    raise ConfigError(f"{key}={value!r} is invalid; give a mapping with a 'name' and the plugin's options")


def sink_group(factory: Any) -> str | None:
    """The top-level config group a sink's options live in (its factory's ``config_group``, e.g.
    the Rerun sink's ``rerun``: ``rerun=save``, ``rerun.KEY``), or None: ``sink_options.NAME``."""
    group = getattr(factory, "config_group", None)
    return group if isinstance(group, str) and group else None


def sink_values(cfg: Any, name: str, factory: Any) -> tuple[str, dict[str, Any]]:
    """The config key of sink ``name``'s options and their raw values: its own top-level group's
    (``sink_group``) under ``sink_options.NAME``'s, else ``sink_options.NAME``'s alone."""
    values = dict((cfg.sink_options or {}).get(name) or {})
    group = sink_group(factory)
    if group:
        return group, {**section(getattr(cfg, group, None) or {}, group), **values}
    return f"sink_options.{name}", values
