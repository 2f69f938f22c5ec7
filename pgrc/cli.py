"""The ``pgrc`` command: a Hydra app around ``pgrc.api.run``.

User errors (``PgrcError`` and Hydra composition errors) print one line and exit non-zero without
a traceback; ``HYDRA_FULL_ERROR=1`` shows the traceback, as everywhere in Hydra.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

from .errors import ConfigError, PgrcError

CONFIG_MODULE = "pgrc_conf"


def argv_plugins(argv: list[str]) -> list[str]:
    """The ``plugins=[...]`` modules named on the command line (their options need schemas too)."""
    mods: list[str] = []
    for a in argv:
        key, _, value = a.partition("=")
        if key.lstrip("+~") == "plugins" and value:
            mods += [m.strip().strip("'\"") for m in value.strip().strip("[]").split(",") if m.strip()]
    return mods


def register_configs(argv: list[str] = ()) -> None:
    """Put the schemas in Hydra's ConfigStore (called by the app, never at import): the run's
    ``RunConfig`` and every installed plugin's ``Options`` as its config-group option."""
    from hydra.core.config_store import ConfigStore

    from .config import RunConfig
    from .options import register_schemas
    from .plugins import load_registry

    ConfigStore.instance().store(name="pgrc_schema", node=RunConfig)
    from .experiment import import_plugins

    try:
        register_schemas(load_registry(import_plugins(argv_plugins(list(argv)))))
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))


def fail(message: str, code: int = 2) -> None:
    print(f"pgrc: error: {message}", file=sys.stderr)
    raise SystemExit(code)


def _full_error() -> bool:
    return os.environ.get("HYDRA_FULL_ERROR") == "1"


def precheck(argv: list[str]) -> None:
    """Compose the config once with the public compose API, so a bad override fails with one
    line (Hydra's own messages span several). Multiruns and Hydra's flags are left to Hydra."""
    if any(a.startswith("-") for a in argv) or any("," in a.split("=", 1)[-1] and not a.split("=", 1)[-1].startswith(("[", "{")) for a in argv):
        return
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from .config import RunConfig, validate

    # Hydra's own keys are Hydra's business, except the search path (it adds config options) and
    # the run directory (checked here, before Hydra creates it)
    keep = ("hydra.searchpath=", "hydra.run.dir=")
    overrides = [a for a in argv if not a.startswith("hydra.") or a.startswith(keep)]
    try:
        with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
            cfg = compose("config", overrides=overrides, return_hydra_config=True)
            _check_overrides(argv, overrides, compose)
            run_dir = str(cfg.hydra.run.dir)
            cfg = compose("config", overrides=overrides)
            check_added_keys(cfg)
            run_cfg = OmegaConf.to_object(cfg)
            assert isinstance(run_cfg, RunConfig)
            validate(run_cfg)
            check_plan(run_cfg)
        check_run_dir(run_dir)
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))
    except Exception as exc:
        if _full_error():
            raise
        fail(describe_composition_error(exc))
    finally:
        GlobalHydra.instance().clear()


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
            if k not in valid:
                key = f"{path}.{k}" if path else str(k)
                raise ConfigError(f"unknown key '{key}'; valid keys of {path or 'the config'}: {', '.join(valid)}")
    for k in cfg.keys():
        if path == "" and k == "hydra":
            continue
        check_added_keys(cfg._get_node(k), f"{path}.{k}" if path else str(k))


def check_plan(run_cfg: Any) -> None:
    """Resolve every plugin the run names and plan it (``pgrc.planning``): unknown behaviors,
    terms, bad plugin options and budgets fail here, before any directory is created."""
    from .experiment import import_plugins
    from .planning import make_plan
    from .plugins import load_registry

    make_plan(run_cfg, load_registry(import_plugins(run_cfg.plugins)))


def check_run_dir(path: str) -> None:
    """The run directory must be creatable and writable, and hold no run yet (nothing is written
    here; a used directory is continued with pgrc-resume, docs/resume.md)."""
    from .resume import refuse_used_dir

    refuse_used_dir(path)
    p = Path(path).absolute()
    probe = p
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"hydra.run.dir={path}: {probe} is a file, not a directory; give a directory path")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"hydra.run.dir={path}: {probe} is not writable; give a directory you can write to")


def _check_overrides(argv: list[str], overrides: list[str], compose: Any) -> None:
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

    from .config import RunConfig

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


@hydra.main(config_path=f"pkg://{CONFIG_MODULE}", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig

    from .api import run_from_config

    run_dir = HydraConfig.get().runtime.output_dir
    try:
        results = run_from_config(cfg, run_dir)
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))
    except KeyboardInterrupt:
        from .interrupt import exit_code

        print(f"pgrc: interrupted; what was evaluated is in {run_dir}; continue with 'pgrc-resume {run_dir}'",
              file=sys.stderr)
        raise SystemExit(exit_code())
    best = results["best"]["fitness"]
    return float(best) if best is not None else None


from .start import start_overrides  # noqa: E402


def main() -> None:
    sys.argv[1:] = start_overrides(sys.argv[1:])  # start.from=X, start.set.g.p=v (pgrc/start.py)
    register_configs(sys.argv[1:])
    precheck(sys.argv[1:])
    if "hydra/sweeper=optuna" in sys.argv and not any(a.startswith("hydra.sweeper.direction=") for a in sys.argv):
        sys.argv.append("hydra.sweeper.direction=maximize")  # a job returns its best fitness: higher is better
    _app()


if __name__ == "__main__":
    main()
