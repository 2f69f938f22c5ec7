"""The ``pgrc`` command: a Hydra app around ``pgrc.api.run``; its inputs are checked first (pgrc/commands/precheck.py).

User errors (``PgrcError`` and Hydra composition errors) print one line and exit non-zero without
a traceback; ``HYDRA_FULL_ERROR=1`` shows the traceback, as everywhere in Hydra.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import hydra
from omegaconf import DictConfig

from pgrc.commands.precheck import (
    CONFIG_MODULE,
    _full_error,
    fail,
    precheck,
    single_run,
)
from pgrc.errors import PgrcError, one_line


def argv_plugins(argv: list[str]) -> list[str]:
    """The ``plugins=[...]`` modules named on the command line (their options need schemas too)."""
    mods: list[str] = []
    for a in argv:
        key, _, value = a.partition("=")
        if key.lstrip("+~") == "plugins" and value:
            mods += [m.strip().strip("'\"") for m in value.strip().strip("[]").split(",") if m.strip()]
    return mods


def sink_option_overrides(argv: list[str]) -> list[str]:
    """``sink_options.NAME.KEY=VALUE`` as the docs write it: Hydra's struct config refuses a key the
    composed config lacks unless it is added with ``+`` (and refuses ``+`` on one a preset already
    set), so pgrc passes it on as ``++sink_options.NAME.KEY=VALUE`` (add or override). The sink's
    ``Options`` check the key and value at planning, in one line."""
    return [f"++{a}" if a.startswith("sink_options.") and "=" in a else a for a in argv]


def register_configs(argv: list[str] = ()) -> tuple[list[str], Any]:
    """Put the schemas in Hydra's ConfigStore (called by the app, never at import): the run's
    (``RunConfig`` with the sinks' own config groups, ``pgrc.config.schema``) and every installed
    plugin's ``Options`` as its config-group option. Returns
    ``(modules, registry)``: the plugin modules the command line names and the registry built
    for them, which the run goes on with."""
    from hydra.core.config_store import ConfigStore

    from pgrc.config import schema
    from pgrc.evaluation.experiment import import_plugins
    from pgrc.options import register_schemas, sink_group
    from pgrc.plugins import load_registry

    modules = argv_plugins(list(argv))
    try:
        registry = load_registry(import_plugins(modules))
        groups = [g for _, _, factory, _ in registry.sinks.items() if (g := sink_group(factory))]
        ConfigStore.instance().store(name="pgrc_schema", node=schema(groups))  # RunConfig + the sinks' groups
        register_schemas(registry)  # a world's bad defaults: one line
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))
    return modules, registry


#: (modules, registry) the command built for its command line's plugin modules: a multirun's jobs
#: that run in this process (Hydra's basic launcher) go on with it instead of building their own
_KNOWN: tuple[list[str], Any] | None = None


def _job(cfg: DictConfig, checked: Any = None) -> float | None:
    """One job: the run of ``cfg`` in the directory Hydra made for it. ``checked``: the precheck's
    config, registry and plan of this very config (a single run), or None (a multirun's job,
    planned here, with the command's registry when it names the same plugin modules)."""
    from hydra.core.hydra_config import HydraConfig

    from pgrc.api import run, to_run_config

    run_dir = HydraConfig.get().runtime.output_dir
    try:
        if checked is None:
            run_cfg = to_run_config(cfg)
            same = _KNOWN is not None and list(run_cfg.plugins) == list(_KNOWN[0])
            results = run(run_cfg, run_dir, registry=_KNOWN[1] if same else None)
        else:
            results = run(checked.config, run_dir, registry=checked.registry, plan=checked.plan)
    except PgrcError as exc:
        if _full_error():
            raise
        fail(str(exc))
    except OSError as exc:  # the run directory cannot be written (a full or read-only disk)
        if _full_error():
            raise
        fail(f"cannot write the run directory {run_dir}: {one_line(exc)}; once that is fixed, "
             f"continue it with 'pgrc-resume {run_dir}'")
    except KeyboardInterrupt:
        from pgrc.runs.interrupt import exit_code

        print(f"pgrc: interrupted; what was evaluated is in {run_dir}; continue with 'pgrc-resume {run_dir}'",
              file=sys.stderr)
        raise SystemExit(exit_code())
    best = results["best"]["fitness"]
    return float(best) if best is not None else None


@hydra.main(config_path=f"pkg://{CONFIG_MODULE}", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> float | None:
    """Hydra's own app: a multirun (its launcher and sweeper), and Hydra's flags (--help, --cfg, ...)."""
    return _job(cfg)


def run_once(argv: list[str], known: tuple[list[str], Any]) -> None:
    """A single run in one pass: the config composed once (Hydra's compose API: the same loader,
    schemas and overrides as ``@hydra.main``), checked and planned once, before anything is
    written; then Hydra's own job runner makes the run directory (``.hydra/``, the log) and runs
    it with what the check built (pgrc.api.run: the registry and plan are not built again)."""
    from hydra import compose, initialize_config_module
    from hydra._internal.callbacks import Callbacks
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.utils import run_job
    from hydra.types import HydraContext
    from omegaconf import read_write

    from pgrc.commands.precheck import (
        _searchpath_warnings,
        check_composed,
        check_run_dir,
        one_line_errors,
    )

    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        with one_line_errors():
            with _searchpath_warnings():
                cfg = compose("config", overrides=argv + ["hydra.mode=RUN"], return_hydra_config=True)
            checked = check_composed(cfg, argv, compose, known)
            with read_write(cfg.hydra):
                cfg.hydra.run.dir = str(cfg.hydra.run.dir)  # resolved once (${now:...}): the one checked is made
            check_run_dir(cfg.hydra.run.dir)
            from pgrc.runs import runfiles

            runfiles.claim_fresh(cfg.hydra.run.dir)  # made and locked here: of two runs into it, one goes on
        callbacks = Callbacks(cfg)
        callbacks.on_run_start(config=cfg, config_name="config")
        ret = run_job(hydra_context=HydraContext(config_loader=GlobalHydra.instance().config_loader(),
                                                 callbacks=callbacks),
                      task_function=lambda task_cfg: _job(task_cfg, checked), config=cfg,
                      job_dir_key="hydra.run.dir", job_subdir_key=None)
        callbacks.on_run_end(config=cfg, config_name="config", job_return=ret)
        from pgrc.runs import runfiles

        runfiles.release(cfg.hydra.run.dir)  # the run is over: another process may continue it
        _ = ret.return_value  # a job that raised raises here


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
    argv = start_overrides(sys.argv[1:])  # start.from=X, start.set.g.p=v (pgrc/learning/start.py)
    argv = sink_option_overrides(argv)  # sink_options.NAME.KEY=v without '+'
    argv = sweep_subdir(argv)
    known = register_configs(argv)
    if single_run(argv):
        run_once(argv, known)
        return
    precheck(argv, known)  # a multirun: every value a sweep lists, before the sweep's directory exists
    # a launcher's workers (joblib's loky processes, its resource tracker) are Python processes
    # started with -m/-c, which put the working directory first on sys.path: started safe, none
    # imports a module from it (pgrc's own workers start with -P)
    os.environ["PYTHONSAFEPATH"] = "1"
    global _KNOWN
    _KNOWN = known
    if "hydra/sweeper=optuna" in argv and not any(a.startswith("hydra.sweeper.direction=") for a in argv):
        argv.append("hydra.sweeper.direction=maximize")  # a job returns its best fitness: higher is better
    sys.argv[1:] = argv
    if not any(a in CONFIG_FLAGS or a.startswith(("--cfg=", "-c=")) for a in argv):
        _app()
        return
    import contextlib
    import io

    shown = io.StringIO()
    try:
        with contextlib.redirect_stdout(shown):
            _app()
    finally:
        print(as_typed(shown.getvalue()), end="")


#: Hydra's flags that print the config (pgrc --help, pgrc --cfg job)
CONFIG_FLAGS = ("--help", "-h", "--cfg", "-c")


def as_typed(text: str) -> str:
    """The config as Hydra prints it, with ``start.from_`` (the schema's field: ``from`` is a Python
    keyword) spelled ``start.from``, as it is typed on the command line (``start_overrides``)."""
    import re

    return re.sub(r"(?m)^(start:\n(?:[ ]+.*\n)*?[ ]+)from_:", r"\1from:", text)


if __name__ == "__main__":
    main()
