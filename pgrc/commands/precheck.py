"""The precheck of the ``pgrc`` command's inputs: before Hydra creates a run directory, the config
is composed with the public compose API and checked (overrides, added keys, booleans, the plan,
the run directory), so a bad input fails with one line (Hydra's own messages span several) and
no directory is left behind. A multirun is checked job by job for every value a sweep lists.

``fail`` prints that one line and exits; ``HYDRA_FULL_ERROR=1`` shows the traceback instead.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from pgrc.errors import ConfigError, PgrcError

#: the package of pgrc's Hydra configs (conf/, installed as pgrc_conf)
CONFIG_MODULE = "pgrc_conf"


def fail(message: str, code: int = 2) -> None:
    print(f"pgrc: error: {message}", file=sys.stderr)
    raise SystemExit(code)


def _full_error() -> bool:
    return os.environ.get("HYDRA_FULL_ERROR") == "1"


MULTIRUN_FLAGS = ("-m", "--multirun")


def single_run(argv: list[str]) -> bool:
    """The command line asks for one run: no flag (``-m``, ``--help``, ``--cfg``, ...: Hydra's), and
    no sweep (``seed=0,1`` without ``-m`` is Hydra's to refuse)."""
    if any(a.startswith("-") for a in argv):
        return False
    return not any("," in a.split("=", 1)[-1] and not a.split("=", 1)[-1].startswith(("[", "{")) for a in argv)


def precheck(argv: list[str], known: Any = None) -> None:
    """Compose the config with the public compose API, so a bad override fails with one line
    (Hydra's own messages span several), before Hydra creates a directory. A multirun (``-m``)
    is checked job by job for every value a sweep lists (each swept key's values in turn, the
    others at their first value: linear in the sweep's size, not its product); a sweeper's
    interval is left to the sweeper. Hydra's other flags (``--help``, ``--cfg``, ...) are Hydra's."""
    flags = [a for a in argv if a.startswith("-")]
    if any(a not in MULTIRUN_FLAGS for a in flags):
        return
    rest = [a for a in argv if not a.startswith("-")]
    if flags:
        jobs = sweep_samples(rest)
        if jobs is None:
            return  # Hydra says what is wrong with the sweep's syntax
        for job in jobs:
            _precheck_job(job, multirun=True, known=known)
        return
    if any("," in a.split("=", 1)[-1] and not a.split("=", 1)[-1].startswith(("[", "{")) for a in argv):
        return  # a sweep without -m: Hydra's own message
    _precheck_job(argv, multirun=False, known=known)


def sweep_samples(argv: list[str]) -> list[list[str]] | None:
    """The override lists of the jobs that together use every value of every enumerable sweep
    (``seed=0,1,2 algorithm=pg,pgrc`` → 4 jobs: the first of each, then each further value)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(argv)
    except Exception:
        return None
    base, sweeps = [], []
    for raw, o in zip(argv, parsed):
        if not o.is_sweep_override():
            base.append(raw)
            continue
        try:
            values = list(o.sweep_string_iterator())
        except Exception:  # an interval or a tag: values a sweeper draws later
            continue
        if not values:
            continue
        sweeps.append((len(base), f"{o.get_key_element()}=", values))
        base.append(f"{o.get_key_element()}={values[0]}")
    jobs = [base]
    for i, key, values in sweeps:
        for v in values[1:]:
            job = list(base)
            job[i] = key + v
            jobs.append(job)
    return jobs


@dataclasses.dataclass
class Checked:
    """One run's input as the precheck found it: the config, the registry of its plugins and its
    plan (every check made), handed on to the run so that none of them is built twice."""

    config: Any  # pgrc.config.RunConfig
    registry: Any  # pgrc.plugins.Registry
    plan: Any  # pgrc.learning.planning.Plan


def _precheck_job(argv: list[str], multirun: bool, known: Any = None) -> None:
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    # Hydra's own keys are Hydra's business, except the search path (it adds config options) and
    # the run directory (checked here, before Hydra creates it)
    keep = ("hydra.searchpath=", "hydra.run.dir=")
    overrides = [a for a in argv if not a.startswith("hydra.") or a.startswith(keep)]
    try:
        with one_line_errors(), initialize_config_module(CONFIG_MODULE, version_base="1.3"), _searchpath_warnings():
            cfg = compose("config", overrides=overrides, return_hydra_config=True)
            check_composed(cfg, overrides, compose, known)
            if not multirun:  # a multirun's jobs get their directories from the sweep
                check_run_dir(str(cfg.hydra.run.dir))
    finally:
        GlobalHydra.instance().clear()


@contextlib.contextmanager
def one_line_errors() -> Any:
    """A bad input (``PgrcError``, or a Hydra/OmegaConf composition error) fails with one line
    (``fail``); ``HYDRA_FULL_ERROR=1`` raises it instead, with its traceback."""
    try:
        yield
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))
    except Exception as exc:
        if _full_error():
            raise
        fail(describe_composition_error(exc))


def check_composed(cfg: DictConfig, overrides: list[str], compose: Any, known: Any = None) -> Checked:
    """Check a composed config (with or without its ``hydra`` node) and plan it. ``known``:
    ``(modules, registry)``, the registry the command built for the plugin modules its command
    line names, used when the config names the same. Raises ``PgrcError`` (or a composition
    error) with what is wrong."""
    from omegaconf import open_dict, read_write

    from pgrc.config import RunConfig
    from pgrc.evaluation.experiment import import_plugins
    from pgrc.learning.planning import make_plan
    from pgrc.plugins import load_registry

    _check_overrides(overrides, compose)
    check_added_keys(cfg)
    check_bools(cfg, overrides)
    task = cfg
    if "hydra" in cfg:
        task = cfg.copy()
        with read_write(task), open_dict(task):
            del task["hydra"]
    run_cfg = OmegaConf.to_object(task)
    assert isinstance(run_cfg, RunConfig)
    if known is not None and list(run_cfg.plugins) == list(known[0]):
        registry = known[1]
    else:  # a preset or a config file names plugin modules of its own
        registry = load_registry(import_plugins(run_cfg.plugins))
    # every plugin the run names resolved and planned (pgrc.learning.planning, which validates the
    # engine's keys first): unknown behaviors, terms, bad plugin options and budgets fail here
    return Checked(run_cfg, registry, make_plan(run_cfg, registry))


@contextlib.contextmanager
def _searchpath_warnings() -> Any:
    """Hydra warns about a ``hydra.searchpath`` entry that does not exist and carries on; here it
    is a bad input (the config options it was to add are missing)."""
    import re
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for w in caught:
        m = re.search(r"provider=hydra.searchpath in command-line, path=(\S+) is not available", str(w.message))
        if m:
            raise ConfigError(f"hydra.searchpath: {m.group(1).rstrip('.')} is not available (no such directory or "
                              "package); give existing config directories, e.g. hydra.searchpath=[file://myconf]")
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def check_bools(cfg: Any, overrides: list[str]) -> None:
    """A true/false key given anything but true or false (``common_random_numbers=2``) is refused:
    OmegaConf would take any non-zero number for true."""
    import dataclasses
    import typing

    from hydra.core.override_parser.overrides_parser import OverridesParser

    for o in OverridesParser.create().parse_overrides(overrides):
        if o.is_sweep_override() or o.is_delete() or o.value_type is None:
            continue
        key = o.key_or_group
        parent_key, _, name = key.rpartition(".")
        parent = OmegaConf.select(cfg, parent_key, default=None) if parent_key else cfg
        typ = OmegaConf.get_type(parent) if isinstance(parent, DictConfig) else None
        if typ is None or not dataclasses.is_dataclass(typ):
            continue
        try:
            hints = typing.get_type_hints(typ)
        except Exception:
            continue
        declared = hints.get(name)
        if declared is bool or (typing.get_origin(declared) is typing.Union and set(typing.get_args(declared)) == {bool, type(None)}):
            value = o.value()
            if not isinstance(value, bool) and not (value is None and declared is not bool):
                raise ConfigError(f"{key}={o.get_value_element_as_str()} is invalid; must be true or false")


def check_added_keys(cfg: Any, path: str = "") -> None:
    """A key added with ``+`` to a typed section (``+algorithm.bogus=1``) is refused like a typo."""
    import dataclasses

    from omegaconf import DictConfig

    if not isinstance(cfg, DictConfig):
        return
    typ = OmegaConf.get_type(cfg)
    if typ is not None and dataclasses.is_dataclass(typ):
        valid = [f.name for f in dataclasses.fields(typ)]
        for k in cfg.keys():
            if k not in valid and not (path == "" and k == "hydra"):
                key = f"{path}.{k}" if path else str(k)
                raise ConfigError(f"unknown key '{key}'; valid keys of {path or 'the config'}: {', '.join(valid)}")
    for k in cfg.keys():
        if path == "" and k == "hydra":
            continue
        check_added_keys(cfg._get_node(k), f"{path}.{k}" if path else str(k))


def check_run_dir(path: str) -> None:
    """The run directory must be creatable and writable, and hold no run yet (nothing is written
    here; a used directory is continued with pgrc-resume, docs/resume.md)."""
    from pgrc.runs.resume import refuse_used_dir

    if not str(path).strip():
        raise ConfigError("hydra.run.dir='' is empty: the run would write into the working directory; give a "
                          "directory path (hydra.run.dir=runs/NAME)")
    if os.path.islink(path):
        raise ConfigError(f"hydra.run.dir={path}: is a symbolic link{'' if os.path.exists(path) else ' to nothing'}; "
                          "a run writes only into a directory it creates: give a path that does not exist yet")
    refuse_used_dir(path)
    p = Path(path).absolute()
    probe = p
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"hydra.run.dir={path}: {probe} is a file, not a directory; give a directory path")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"hydra.run.dir={path}: {probe} is not writable; give a directory you can write to")
    import tempfile

    try:  # permissions are not everything (/proc, a read-only mount): try, and leave nothing
        os.rmdir(tempfile.mkdtemp(prefix=".pgrc-probe-", dir=probe))
    except OSError as exc:
        raise ConfigError(f"hydra.run.dir={path}: cannot create a directory in {probe} ({exc.strerror}); "
                          "give a directory you can write to") from None


def _check_overrides(overrides: list[str], compose: Any) -> None:
    """Overrides Hydra accepts but that do not do what they say."""
    base = None
    for a in overrides:
        key, _, value = a.partition("=")
        if not key.startswith("+") and value.strip() in ("{}", "[]") and "/" not in key and not key.startswith("~"):
            node_key = key.lstrip("+")
            if base is None:
                base = compose("config", overrides=[o for o in overrides if not o.startswith("+")])
            if not isinstance(OmegaConf.select(base, node_key, default=None), DictConfig):
                continue  # a list (layers=[]) is replaced, not merged: [] means what it says
            raise ConfigError(f"{node_key}={value.strip()} merges nothing into {node_key}; to empty it and give "
                              f"your own: '~{node_key}' '+{node_key}={{NAME: [...]}}'")
        if key.startswith("+") and not key.startswith("++") and "/" not in key:
            name = key[1:]
            if base is None:
                others = [o for o in overrides if not o.startswith("+")]
                base = compose("config", overrides=others)
            existing = OmegaConf.select(base, name, default=None)
            empty = hasattr(existing, "__len__") and not isinstance(existing, str) and len(existing) == 0
            if existing is not None and not empty:
                raise ConfigError(f"{name} already exists (from the defaults); '+{name}=...' would replace it "
                                  f"silently: write '{name}=...' to change it, or choose another name to add one")


def describe_composition_error(exc: BaseException) -> str:
    """One line from a Hydra/OmegaConf composition error: the key, the value, what is valid."""
    import re

    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

    chain, c = [], exc
    while c is not None:
        chain.append(c)
        c = c.__cause__ or c.__context__
    deletion = re.search(r"Error merging override ~(\S+)", str(exc))
    if deletion and any("does not support deletion" in str(c) for c in chain):
        key = deletion.group(1)
        hint = (" (the weights come with the world, scenario=NAME; fitness.weights.TERM=0 turns a term off)"
                if key == "fitness.weights" else "")
        return f"~{key}: {key} is a key of pgrc's schema and cannot be deleted; set it instead{hint}"
    missing = next((c for c in chain if isinstance(c, MissingConfigException)), None)
    if missing is not None:
        m = re.search(r"Could not find '([^']+)'", str(missing))
        path = m.group(1) if m else ""
        group, _, value = path.rpartition("/")
        opts = getattr(missing, "options", None)
        if group and opts is not None:
            return f"unknown {group} '{value}'; known: {', '.join(sorted(opts))}"
        return str(missing).splitlines()[0].strip()
    key_err = next((c for c in chain if isinstance(c, (ConfigKeyError, ConfigAttributeError))), None)
    if key_err is not None and getattr(key_err, "full_key", None):
        key = key_err.full_key
        parent = key.rsplit(".", 1)[0] if "." in key else ""
        obj = getattr(key_err, "object_type", None)
        import dataclasses as _dc

        if obj is not None and _dc.is_dataclass(obj):
            valid = ", ".join(f.name for f in _dc.fields(obj))
        else:
            valid = _valid_keys(parent)
        if parent == "sink_options":
            return (f"unknown key '{key}'; a sink's options are added with '+{key}.KEY=VALUE' "
                    "(the sinks and their options: pgrc-plugins)")
        if parent in ("strategies", "extra_parameters"):
            return (f"unknown key '{key}'; add one with '+{key}=[...]', or replace the whole set with "
                    f"'~{parent}' '+{parent}={{...}}'")
        return f"unknown key '{key}'" + (f"; valid keys of {parent or 'the config'}: {valid}" if valid else "")
    val_err = next((c for c in chain if isinstance(c, ValidationError)), None)
    if val_err is not None:
        return f"{val_err.full_key}: {str(val_err).splitlines()[0]}"
    lines = [l.strip() for l in str(exc).splitlines() if l.strip()]
    return " ".join(lines[:2]) if lines else type(exc).__name__


def _valid_keys(parent: str) -> str:
    import dataclasses

    from pgrc.config import RunConfig

    node = RunConfig
    for part in filter(None, parent.split(".")):
        fields = {f.name: f for f in dataclasses.fields(node)}
        if part not in fields:
            return ""
        default = fields[part].default_factory() if fields[part].default_factory is not dataclasses.MISSING else None
        if not dataclasses.is_dataclass(default):
            return ""
        node = type(default)
    return ", ".join(f.name for f in dataclasses.fields(node))
