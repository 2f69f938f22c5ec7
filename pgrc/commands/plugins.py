"""``pgrc-plugins``: what the installed plugins provide.

    pgrc-plugins                     # every plugin and everything it registered
    pgrc-plugins --world synthetic   # only what belongs to one world (and the world-free kinds)
    pgrc-plugins --json              # the same as JSON
    pgrc-plugins --options           # every option of every plugin: default, valid values, meaning
    pgrc-plugins --options pgrc      # ... of the plugins (or engine sections) named pgrc only
    pgrc-plugins --plugin mymod      # also import and register a module, as `pgrc plugins=[mymod]`

It builds the plugin manager and the registry exactly as a run does, so a plugin that cannot be
registered fails here with the same one-line message. Strategies come from two places: plugins
(``pgrc_register_strategies``) and the config group ``strategies`` (``conf/strategies/*.yaml``).
"""

from __future__ import annotations

import argparse
import inspect
import json
import re
import sys
from importlib import resources
from typing import Any, Sequence

from pgrc.commands.tables import print_whole
from pgrc.errors import PgrcError

PROG = "pgrc-plugins"


def _first_line(text: str | None) -> str:
    return (text or "").strip().split("\n", 1)[0].strip()


def _doc(thing: Any) -> str:
    """The ``doc`` class attribute, else the thing's own docstring (not an inherited one)."""
    own = getattr(thing, "doc", "") or (thing.__dict__.get("__doc__") if hasattr(thing, "__dict__") else None)
    if own is None and not inspect.isclass(thing):
        own = inspect.getdoc(thing)  # a factory function's docstring
    line = _first_line(own)
    return "" if line.startswith(":") else line  # a parameter list is not a description


def _plugin(source: str) -> str:
    m = re.fullmatch(r"plugin '(.*)'", source)
    return m.group(1) if m else source


def _qualname(thing: Any) -> str:
    return f"{getattr(thing, '__module__', '?')}.{getattr(thing, '__qualname__', repr(thing))}"


def _options(cls: Any) -> dict[str, Any]:
    """A plugin's options and their defaults: its ``Options`` dataclass, else its keyword arguments."""
    import dataclasses

    from pgrc.options import options_of

    opts = options_of(cls)
    if opts is not None:
        return {f.name: (f.default if f.default is not dataclasses.MISSING else
                         f.default_factory() if f.default_factory is not dataclasses.MISSING else None)
                for f in dataclasses.fields(opts)}
    if not inspect.isclass(cls):
        return {}
    params = list(inspect.signature(cls.__init__).parameters.values())[1:]
    return {p.name: (None if p.default is inspect.Parameter.empty else p.default)
            for p in params if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}


def _details(cls: Any) -> list[dict[str, Any]]:
    """A plugin's options as ``{key, default, valid, meaning}`` (``pgrc.options.describe``); valid and
    meaning are empty for a field that declares no metadata (a plain dataclass)."""
    from pgrc.options import describe, options_of

    return describe(options_of(cls))


#: the engine's own sections whose fields declare their meaning and bounds (``pgrc.config``)
ENGINE_SECTIONS = ("budget", "final", "selection", "faults")


def engine_options() -> list[dict[str, Any]]:
    import dataclasses

    from pgrc.config import RunConfig
    from pgrc.options import describe

    types = {f.name: f.default_factory for f in dataclasses.fields(RunConfig)}
    return [{"name": name, "option_details": describe(types[name])} for name in ENGINE_SECTIONS]


def config_strategies() -> list[dict[str, Any]]:
    """The strategy sets of the ``strategies`` config group (``strategies=NAME``)."""
    from omegaconf import OmegaConf

    out = []
    folder = resources.files("pgrc_conf") / "strategies"
    for f in sorted(folder.iterdir(), key=lambda f: f.name):
        if f.name.endswith(".yaml"):
            chains = OmegaConf.to_container(OmegaConf.create(f.read_text()))
            for name, chain in (chains or {}).items():
                out.append({"name": name, "behaviors": list(chain), "source": f"config strategies={f.name[:-5]}"})
    return out


def collect(world: str | None = None, extra_modules: Sequence[str] = ()) -> dict[str, Any]:
    """Everything the installed plugins registered, as plain data (``world`` filters world-bound kinds)."""
    from pgrc.evaluation.experiment import import_plugins
    from pgrc.options import sink_group
    from pgrc.plugins import Registry, make_plugin_manager

    pm = make_plugin_manager(import_plugins(list(extra_modules)))
    reg = Registry().collect(pm)
    reg.check_behavior_groups()
    dists = {id(plugin): f"{d.project_name} {d.version}" for plugin, d in pm.list_plugin_distinfo()}

    def keep(w: str) -> bool:
        return world is None or w == world

    data: dict[str, Any] = {
        "plugins": [
            {"name": name, "module": getattr(plugin, "__name__", repr(plugin)), "distribution": dists.get(id(plugin), "")}
            for name, plugin in sorted(pm.list_name_plugin(), key=lambda np_: np_[0])
        ],
        "behaviors": [
            {"world": w, "name": n, "role": c.role, "groups": list(c.groups), "plugin": _plugin(s), "doc": _doc(c)}
            for w, n, c, s in reg.behaviors.items() if keep(w)
        ],
        "parameter_groups": [
            {"world": w, "name": n, "plugin": _plugin(s), "doc": _first_line(g.doc),
             "parameters": [{"name": p.name, "low": p.low, "high": p.high, "init": p.init} for p in g.parameters]}
            for w, n, g, s in reg.groups.items() if keep(w)
        ],
        "fitness_terms": [
            {"world": w, "name": n, "role": c.role, "plugin": _plugin(s), "doc": _doc(c)}
            for w, n, c, s in reg.terms.items() if keep(w)
        ],
        "scenarios": [
            {"name": n, "world": c.world, "options": _options(c), "option_details": _details(c), "plugin": _plugin(s),
             "doc": _doc(c)}
            for _, n, c, s in reg.scenarios.items() if keep(c.world)
        ],
        "strategies": [
            {"name": n, "behaviors": chain, "source": f"plugin {_plugin(s)}"} for _, n, chain, s in reg.strategies.items()
        ] + config_strategies(),
    }
    for s in data["strategies"]:  # pgrc refuses a strategy with an unknown behavior: so does the listing
        reg.check_strategy(s["name"], s["behaviors"], s["source"])
    for key, kind in (("optimizers", reg.optimizers), ("evaluators", reg.evaluators), ("sinks", reg.sinks)):
        data[key] = [{"name": n, "object": _qualname(t), "options": _options(t) if key != "sinks" or
                      _is_options(t) else {}, "option_details": _details(t), "plugin": _plugin(s), "doc": _doc(t),
                      **({"config_key": sink_group(t) or f"sink_options.{n}"} if key == "sinks" else {})}
                     for _, n, t, s in kind.items()]
    data["engine"] = engine_options()
    return data


def _is_options(thing: Any) -> bool:
    from pgrc.options import options_of

    return options_of(thing) is not None


# -- rich output ---------------------------------------------------------------------------------

_COLUMNS = {  # section: [(header, how to show a row)]
    "plugins": [("name", "name"), ("module", "module"), ("distribution", "distribution")],
    "behaviors": [("world", "world"), ("name", "name"), ("role", "role"),
                  ("groups", lambda r: ", ".join(r["groups"])), ("plugin", "plugin"), ("doc", "doc")],
    "parameter_groups": [("world", "world"), ("name", "name"), ("plugin", "plugin"),
                         ("parameters [low, high] init", lambda r: "\n".join(
                             f"{p['name']} [{p['low']:g}, {p['high']:g}] {p['init']:g}" for p in r["parameters"]))],
    "fitness_terms": [("world", "world"), ("name", "name"), ("role", "role"), ("plugin", "plugin"), ("doc", "doc")],
    "scenarios": [("name", "name"), ("world", "world"),
                  ("options", lambda r: ", ".join(f"{k}={v!r}" for k, v in r["options"].items())),
                  ("plugin", "plugin"), ("doc", "doc")],
    "strategies": [("name", "name"), ("behaviors", lambda r: " → ".join(r["behaviors"])), ("source", "source")],
    "optimizers": [("name", "name"), ("options", lambda r: ", ".join(f"{k}={v!r}" for k, v in r["options"].items())), ("plugin", "plugin"), ("doc", "doc")],
    "evaluators": [("name", "name"), ("options", lambda r: ", ".join(f"{k}={v!r}" for k, v in r["options"].items())), ("plugin", "plugin"), ("doc", "doc")],
    "sinks": [("name", "name"), ("options", lambda r: ", ".join(f"{k}={v!r}" for k, v in r["options"].items())), ("plugin", "plugin"), ("doc", "doc")],
}


def print_tables(data: dict[str, Any], console: Any, omit: Sequence[str] = ()) -> None:
    from rich.table import Table
    from rich.text import Text

    wrapping = {"doc", "behaviors", "object", "module", "options", "parameters [low, high] init"}
    for section, columns in _COLUMNS.items():
        rows = data[section]
        columns = [c for c in columns if c[0] not in omit]
        table = Table(title=f"{section.replace('_', ' ')} ({len(rows)})", title_justify="left")
        for header, _ in columns:  # names never wrap; documentation does
            table.add_column(Text(header), overflow="fold", no_wrap=header not in wrapping)
        for r in rows:  # Text: brackets in values are not rich markup
            table.add_row(*(Text(str(get(r) if callable(get) else r[get])) for _, get in columns))
        print_whole(console, table)  # also piped


#: the option tables: (kind in the data, the config key its options live under)
_OPTION_KINDS = [("optimizers", "algorithm"), ("evaluators", "evaluator"), ("scenarios", "scenario.options"),
                 ("sinks", "sink_options.NAME or the sink's own group"), ("engine", "")]


def print_options(data: dict[str, Any], console: Any, only: str | None = None) -> int:
    """One table per plugin (and engine section) that has options: key, default, valid, meaning.
    ``only``: the plugins or sections of that name. Returns how many tables it printed."""
    from rich.table import Table
    from rich.text import Text

    from pgrc.options import fmt

    shown = 0
    for kind, where in _OPTION_KINDS:
        for r in data[kind]:
            rows = r.get("option_details") or []
            if not rows or (only and r["name"] != only):
                continue
            prefix = (f"{where}." if kind != "sinks" else f"{r['config_key']}.") if kind != "engine" else f"{r['name']}."
            title = f"{r['name']}'s options ({kind[:-1] if kind != 'engine' else 'engine section'}"
            title += f", {where.split('.')[0]}={r['name']})" if kind in ("optimizers", "evaluators", "scenarios") else ")"
            table = Table(title=title, title_justify="left")
            table.add_column(Text("key"), no_wrap=True)
            table.add_column(Text("default"), no_wrap=True)
            table.add_column(Text("valid"), overflow="fold")
            table.add_column(Text("meaning"), overflow="fold")
            for o in rows:
                table.add_row(Text(prefix + o["key"]), Text(fmt(o["default"])), Text(o["valid"]), Text(o["meaning"]))
            print_whole(console, table)
            shown += 1
    return shown


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog=PROG, description=_first_line(__doc__))
    parser.add_argument("--world", default=None, help="show only the behaviors, groups, terms and scenarios of this world")
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    parser.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                        help="also import and register this plugin module (repeatable), like plugins=[...]")
    parser.add_argument("--options", nargs="?", const="", default=None, metavar="NAME",
                        help="print every option of every plugin (or of the plugins and engine sections named NAME): "
                             "its default, its valid values and its meaning")
    args = parser.parse_args(argv)
    try:
        data = collect(args.world, args.plugin)
    except PgrcError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    if args.world is not None and not any(data[k] for k in ("behaviors", "parameter_groups", "scenarios")):
        worlds = sorted({r["world"] for r in collect(None, args.plugin)["behaviors"]})
        print(f"{PROG}: error: unknown world '{args.world}'; known: {', '.join(worlds)}", file=sys.stderr)
        raise SystemExit(2)
    if args.json:
        print(json.dumps(data, indent=2))
        return
    from rich.console import Console

    if args.options is not None:
        if not print_options(data, Console(), args.options or None):
            names = sorted({r["name"] for k, _ in _OPTION_KINDS for r in data[k] if r.get("option_details")})
            print(f"{PROG}: error: no options of '{args.options}'; plugins and sections with options: "
                  f"{', '.join(names)}", file=sys.stderr)
            raise SystemExit(2)
        return
    print_tables(data, Console(), omit=["world"] if args.world else [])  # one world: no need to repeat it


if __name__ == "__main__":
    main()
