"""The plugin manager factory and the registry of everything plugins provide.

Discovery follows pluggy's eggsample: ``add_hookspecs`` → ``load_setuptools_entrypoints("pgrc")``
→ ``check_pending`` (a misspelled ``pgrc_`` hook fails here). Nothing happens at import time:
``load_registry()`` builds a fresh manager and registry each call.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import pluggy

from pgrc import hookspecs
from pgrc.errors import PluginError
from pgrc.params import ParameterGroup


def make_plugin_manager(extra_plugins: Iterable[object] = (), entry_points: bool = True) -> pluggy.PluginManager:
    """A plugin manager with pgrc's hooks, the ``pgrc`` entry points and ``extra_plugins``."""
    pm = pluggy.PluginManager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    try:  # pluggy validates hook signatures in register() and unknown hooks in check_pending()
        if entry_points:
            pm.load_setuptools_entrypoints(hookspecs.PROJECT)
        for plugin in extra_plugins:
            pm.register(plugin)
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginError(f"plugin {_plugin_name(pm, exc.plugin)}: {_invalid_hook(pm, exc)}") from None
    except PluginError:
        raise
    except Exception as exc:  # an entry-point module that fails to import (raises, syntax error)
        raise PluginError(f"a plugin of the '{hookspecs.PROJECT}' entry-point group failed to load: "
                          f"{type(exc).__name__}: {exc}{_failing_entry_point()}") from None
    return pm


def _failing_entry_point() -> str:
    """Which ``pgrc`` entry point cannot be imported (for the one-line error)."""
    from importlib.metadata import entry_points

    for ep in entry_points(group=hookspecs.PROJECT):
        try:
            ep.load()
        except Exception:
            return f" (entry point '{ep.name} = {ep.value}' of package '{ep.dist.name if ep.dist else '?'}')"
    return ""


def _hook_names() -> list[str]:
    return sorted(n for n in dir(hookspecs) if n.startswith(f"{hookspecs.PROJECT}_"))


def _invalid_hook(pm: pluggy.PluginManager, exc: pluggy.PluginValidationError) -> str:
    """One line saying which hook implementation is wrong and what would be valid."""
    plugin = exc.plugin
    for attr in dir(plugin):
        if pm.parse_hookimpl_opts(plugin, attr) is None:
            continue
        if attr not in _hook_names():
            return f"unknown hook '{attr}'; known hooks: {', '.join(_hook_names())}"
        expected = list(inspect.signature(getattr(hookspecs, attr)).parameters)
        declared = list(inspect.signature(getattr(plugin, attr)).parameters)
        extra = [a for a in declared if a not in expected]
        if extra:
            return (f"hook {attr}({', '.join(declared)}) has argument(s) {', '.join(extra)} that the hook does "
                    f"not provide; valid: {attr}({', '.join(expected)})")
    return " ".join(str(exc).split())


def _plugin_name(pm: pluggy.PluginManager, plugin: object) -> str:
    name = pm.get_name(plugin) or getattr(plugin, "__name__", repr(plugin))
    return f"'{name}'"


def _known(names: Iterable[str]) -> str:
    names = sorted(names)
    return ", ".join(names) if names else "(none registered)"


@dataclass
class _Kind:
    """One registry table: (world or '', name) -> (thing, source)."""

    label: str  # "behavior", "scenario", ...
    entries: dict[tuple[str, str], tuple[Any, str]] = field(default_factory=dict)

    def add(self, world: str, name: str, thing: Any, source: str) -> None:
        if not isinstance(name, str) or not name:
            raise PluginError(f"{source}: a {self.label} needs a non-empty string name, got {name!r}")
        key = (world, name)
        if key in self.entries:
            other = self.entries[key][1]
            where = f" in world '{world}'" if world else ""
            raise PluginError(f"{self.label} '{name}'{where} registered twice: by {other} and by {source}")
        self.entries[key] = (thing, source)

    def get(self, name: str, world: str = "", hint: str = "") -> Any:
        try:
            return self.entries[(world, name)][0]
        except KeyError:
            where = f" in world '{world}'" if world else ""
            known = _known(n for (w, n) in self.entries if w == world)
            raise PluginError(f"unknown {self.label} '{name}'{where}{hint}; known: {known}") from None

    def names(self, world: str = "") -> list[str]:
        return sorted(n for (w, n) in self.entries if w == world)

    def items(self) -> list[tuple[str, str, Any, str]]:
        return [(w, n, t, s) for (w, n), (t, s) in sorted(self.entries.items())]


class Registry:
    """Everything the installed plugins registered, checked as it arrives."""

    def __init__(self) -> None:
        self.behaviors = _Kind("behavior")
        self.groups = _Kind("parameter group")
        self.terms = _Kind("fitness term")
        self.scenarios = _Kind("scenario")
        self.strategies = _Kind("strategy")
        self.optimizers = _Kind("algorithm")
        self.evaluators = _Kind("evaluator")
        self.sinks = _Kind("sink")

    # -- collection -------------------------------------------------------------------------

    def collect(self, pm: pluggy.PluginManager) -> "Registry":
        hooks = [
            ("pgrc_register_parameter_groups", self._add_group),
            ("pgrc_register_behaviors", self._add_behavior),
            ("pgrc_register_fitness_terms", self._add_term),
            ("pgrc_register_scenarios", self._add_scenario),
            ("pgrc_register_strategies", self._add_strategy),
            ("pgrc_register_optimizers", self._add_named(self.optimizers)),
            ("pgrc_register_evaluators", self._add_named(self.evaluators)),
            ("pgrc_register_sinks", self._add_named(self.sinks)),
        ]
        for hook_name, adder in hooks:
            hook = getattr(pm.hook, hook_name)
            for impl in hook.get_hookimpls():
                source = f"plugin '{impl.plugin_name}'"

                def register(*args: Any, _adder: Callable = adder, _source: str = source) -> None:
                    _adder(*args, source=_source)

                try:
                    impl.function(register=register)
                except PluginError:
                    raise
                except Exception as exc:  # a plugin that raises while registering
                    raise PluginError(f"{source} failed in {hook_name}: {type(exc).__name__}: {exc}") from exc
        return self

    def _add_group(self, group: ParameterGroup, *, source: str) -> None:
        if not isinstance(group, ParameterGroup):
            raise PluginError(f"{source}: pgrc_register_parameter_groups expects ParameterGroup, got {group!r}")
        self.groups.add(group.world, group.name, group, source)

    def _add_behavior(self, cls: type, *, source: str) -> None:
        from pgrc.world import Behavior

        if not (inspect.isclass(cls) and issubclass(cls, Behavior)):
            raise PluginError(f"{source}: pgrc_register_behaviors expects a Behavior subclass, got {cls!r}")
        for attr in ("name", "role", "world"):
            if not isinstance(getattr(cls, attr, None), str):
                raise PluginError(f"{source}: behavior {cls.__name__} must set the class attribute '{attr}'")
        self.behaviors.add(cls.world, cls.name, cls, source)

    def _add_term(self, cls: type, *, source: str) -> None:
        from pgrc.world import FitnessTerm

        if not (inspect.isclass(cls) and issubclass(cls, FitnessTerm)):
            raise PluginError(f"{source}: pgrc_register_fitness_terms expects a FitnessTerm subclass, got {cls!r}")
        self.terms.add(cls.world, cls.name, cls, source)

    def _add_scenario(self, cls: type, *, source: str) -> None:
        from pgrc.world import Scenario

        if not (inspect.isclass(cls) and issubclass(cls, Scenario)):
            raise PluginError(f"{source}: pgrc_register_scenarios expects a Scenario subclass, got {cls!r}")
        self.scenarios.add("", cls.name, cls, source)

    def _add_strategy(self, name: str, chain: list[str], *, source: str) -> None:
        if not chain:
            raise PluginError(f"strategy '{name}' ({source}) is empty; give a list of behavior names")
        self.strategies.add("", name, list(chain), source)

    def _add_named(self, kind: _Kind) -> Callable:
        def add(name: str, thing: Any, *, source: str) -> None:
            kind.add("", name, thing, source)

        return add

    # -- lookups ----------------------------------------------------------------------------

    def behavior(self, name: str, world: str) -> type:
        return self.behaviors.get(name, world)

    def group(self, name: str, world: str) -> ParameterGroup:
        return self.groups.get(name, world)

    def term(self, name: str, world: str) -> type:
        return self.terms.get(name, world)

    def scenario(self, name: str) -> type:
        return self.scenarios.get(name)

    def check_strategy(self, name: str, chain: Sequence[str], source: str) -> None:
        """A strategy's behaviors all exist in one world, as ``pgrc`` requires when it plans a run
        with it; else ``PluginError`` naming the first unknown one and the known ones."""
        worlds = sorted({w for (w, _) in self.behaviors.entries})
        known = {w: sum((w, b) in self.behaviors.entries for b in chain) for w in worlds}
        if any(n == len(chain) for n in known.values()) or not worlds:
            return
        world = max(worlds, key=lambda w: known[w])
        missing = next(b for b in chain if (world, b) not in self.behaviors.entries)
        raise PluginError(f"strategy '{name}' ({source}) names unknown behavior '{missing}' in world '{world}'; "
                          f"known: {_known(self.behaviors.names(world))}")

    def check_behavior_groups(self) -> None:
        """Every behavior's groups exist in its world."""
        for world, name, cls, source in self.behaviors.items():
            for g in cls.groups:
                if (world, g) not in self.groups.entries:
                    raise PluginError(
                        f"behavior '{name}' ({source}) reads parameter group '{g}', unknown in world "
                        f"'{world}'; known: {_known(self.groups.names(world))}"
                    )


def load_registry(extra_plugins: Iterable[object] = (), entry_points: bool = True) -> Registry:
    """Discover the installed plugins (plus ``extra_plugins``) and collect what they register."""
    pm = make_plugin_manager(extra_plugins, entry_points)
    reg = Registry().collect(pm)
    reg.check_behavior_groups()
    return reg
