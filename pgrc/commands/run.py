"""The ``pgrc`` command: a Hydra app around ``pgrc.api.run``; its inputs are checked first (pgrc/commands/precheck.py).

User errors (``PgrcError`` and Hydra composition errors) print one line and exit non-zero without
a traceback; ``HYDRA_FULL_ERROR=1`` shows the traceback, as everywhere in Hydra.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from pgrc.errors import PgrcError
from pgrc.commands.precheck import CONFIG_MODULE, _full_error, fail, precheck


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

    from pgrc.config import RunConfig
    from pgrc.options import register_schemas
    from pgrc.plugins import load_registry

    ConfigStore.instance().store(name="pgrc_schema", node=RunConfig)
    from pgrc.evaluation.experiment import import_plugins

    try:
        register_schemas(load_registry(import_plugins(argv_plugins(list(argv)))))
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))


@hydra.main(config_path=f"pkg://{CONFIG_MODULE}", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig

    from pgrc.api import run_from_config

    run_dir = HydraConfig.get().runtime.output_dir
    try:
        results = run_from_config(cfg, run_dir)
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))
    except OSError as exc:  # the run directory cannot be written (a full or read-only disk)
        if _full_error():
            raise
        fail(f"cannot write the run directory {run_dir}: {' '.join(str(exc).split())}; once that is fixed, "
             f"continue it with 'pgrc-resume {run_dir}'")
    except KeyboardInterrupt:
        from pgrc.runs.interrupt import exit_code

        print(f"pgrc: interrupted; what was evaluated is in {run_dir}; continue with 'pgrc-resume {run_dir}'",
              file=sys.stderr)
        raise SystemExit(exit_code())
    best = results["best"]["fitness"]
    return float(best) if best is not None else None


from pgrc.learning.start import start_overrides  # noqa: E402


#: the longest name a sweep's job directory may have (most file systems allow 255 bytes)
NAME_MAX = 255


def sweep_subdir(argv: list[str]) -> list[str]:
    """A multirun names each job's directory by its overrides (``hydra.job.override_dirname``,
    conf/config.yaml), readable while short; when some job's name would pass the file system's
    limit, every job of the sweep is named by its number instead (``hydra.sweep.subdir=
    ${hydra.job.num}``; each job's overrides stay in its ``.hydra/overrides.yaml``)."""
    if not any(a in ("-m", "--multirun") for a in argv) or any(a.startswith("hydra.sweep.subdir=") for a in argv):
        return argv
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides([a for a in argv if not a.startswith("-")])
    except Exception:
        return argv  # Hydra says what is wrong with it
    longest = 0
    for o in parsed:
        if o.key_or_group.startswith("hydra.") or o.is_delete():
            continue
        key = o.get_key_element()
        try:
            values = list(o.sweep_string_iterator()) if o.is_sweep_override() else [o.get_value_element_as_str()]
        except Exception:  # a sweeper's interval or tag: its values are numbers drawn later
            values = ["x" * 32]
        longest += 1 + max(len(f"{key}={v}".encode()) for v in values)
    if longest <= NAME_MAX:
        return argv
    return argv + ["hydra.sweep.subdir=${hydra.job.num}"]


def main() -> None:
    sys.argv[1:] = start_overrides(sys.argv[1:])  # start.from=X, start.set.g.p=v (pgrc/learning/start.py)
    sys.argv[1:] = sweep_subdir(sys.argv[1:])
    register_configs(sys.argv[1:])
    precheck(sys.argv[1:])
    if "hydra/sweeper=optuna" in sys.argv and not any(a.startswith("hydra.sweeper.direction=") for a in sys.argv):
        sys.argv.append("hydra.sweeper.direction=maximize")  # a job returns its best fitness: higher is better
    _app()


if __name__ == "__main__":
    main()
