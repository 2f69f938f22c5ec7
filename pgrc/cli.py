"""The ``pgrc`` command: a Hydra app around ``pgrc.api.run``.

User errors (``PgrcError`` and Hydra composition errors) print one line and exit non-zero without
a traceback; ``HYDRA_FULL_ERROR=1`` shows the traceback, as everywhere in Hydra.
"""

from __future__ import annotations

import os
import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from .errors import PgrcError

CONFIG_MODULE = "pgrc_conf"


def register_configs() -> None:
    """Put the schemas in Hydra's ConfigStore (called by the app, never at import)."""
    from hydra.core.config_store import ConfigStore

    from .config import RunConfig

    ConfigStore.instance().store(name="pgrc_schema", node=RunConfig)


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

    # Hydra's own keys are Hydra's business, except the search path: it adds config options
    overrides = [a for a in argv if not a.startswith("hydra.") or a.startswith("hydra.searchpath=")]
    try:
        with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
            cfg = compose("config", overrides=overrides)
            run_cfg = OmegaConf.to_object(cfg)
            assert isinstance(run_cfg, RunConfig)
            validate(run_cfg)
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
        print(f"pgrc: interrupted; what was evaluated is in {run_dir}", file=sys.stderr)
        raise SystemExit(130)
    best = results["best"]["fitness"]
    return float(best) if best is not None else None


from .start import start_overrides  # noqa: E402


def main() -> None:
    register_configs()
    sys.argv[1:] = start_overrides(sys.argv[1:])  # start.from=X, start.set.g.p=v (pgrc/start.py)
    precheck(sys.argv[1:])
    _app()


if __name__ == "__main__":
    main()
