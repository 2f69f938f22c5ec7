"""Shared fixtures, and the two test tiers.

* fast: ``python -m pytest -m "not slow and not benchmark"`` — synthetic and unit tests, in
  process; the target is under 30 s on 2 cores.
* slow: ``python -m pytest -m slow`` — the MuJoCo soccer world, and tests that start
  subprocesses (console scripts, process-pool evaluators, a Rerun server, experiments/ scripts).
* ``python -m pytest`` runs both; ``-m benchmark`` runs the long studies, which every other
  selection leaves out (see ``pytest_collection_modifyitems``).

A test is slow when its module is in ``SLOW_MODULES``, when it is named in ``SLOW_TESTS``, or when
it carries ``@pytest.mark.slow`` itself (or its module sets ``pytestmark = pytest.mark.slow``). A
new test that needs the soccer world or a subprocess belongs to one of these. At the end of a run
that excludes slow tests, any test over ``FAST_TEST_LIMIT_S`` is named, so the fast tier stays fast.
"""

import os
import shutil
import sys
import tomllib
from pathlib import Path

import pytest

from pgrc.presets import strategies

PAPER = strategies("paper")  # conf/strategies/paper.yaml: S1..S5
UNUSED = {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]}

# -- the tiers -------------------------------------------------------------------------------------

#: Whole modules in the slow tier: the MuJoCo soccer world, or subprocesses in nearly every test.
SLOW_MODULES = {
    "test_soccer_world.py",  # MuJoCo soccer physics
    "test_soccer_attack.py",  # MuJoCo soccer physics
    "test_prefix_cache.py",  # MuJoCo soccer physics, cached against simulated prefixes
    "test_example_plugin.py",  # pgrc and pgrc-plugins subprocesses with the example package
    "test_example_soccer_plugin.py",  # the soccer example plugin: subprocesses, MuJoCo soccer physics
    "test_experiments_smoke.py",  # every experiments/ script as a subprocess
    "test_evaluators.py",  # process pools, Ray, launchers, killed workers
    "test_resume.py",  # runs killed and resumed through the console scripts
    "test_signals.py",  # signals sent to pgrc subprocesses
    "test_manual.py",  # pgrc-ask/pgrc-tell and a supervisor as subprocesses
    "test_soccer_speed.py",  # MuJoCo soccer physics
    "test_documented_commands.py",  # every command of README.md and docs/*.md
    "test_reproduce_paper.py",  # the §5 reproduction: MuJoCo runs and offscreen rendering
}
#: Single slow tests of otherwise fast modules (module file name -> test function names; a
#: parametrized test is named without its parameters). "*" with exceptions: every test but those.
SLOW_TESTS = {
    "test_cli.py": {"*", "-test_config_groups_have_options", "-test_every_config_option_composes_and_validates",
                    "-test_pgrc_paper_is_pgrc_with_the_papers_relevance_rule",
                    "-test_primary_config_composes_to_the_demo"},  # the rest run console scripts
    "test_learner.py": {"test_a_dead_worker_is_recorded_and_the_run_goes_on",  # process pool
                        "test_same_seed_gives_identical_journals_with_one_and_two_workers"},  # process pool
    "test_rerun_sink.py": {"test_connect_mode_streams_to_a_running_viewer_server"},  # a rerun server
    "test_scenario_options.py": {"test_a_bad_scenario_option_on_the_command_line_fails_before_any_experiment"},
}
FAST_TEST_LIMIT_S = 5.0  # wall seconds: on a loaded machine this names tests that are merely waiting


def _is_slow(item: pytest.Item) -> bool:
    module = item.path.name
    if module in SLOW_MODULES:
        return True
    names = SLOW_TESTS.get(module, set())
    name = getattr(item, "originalname", None) or item.name.split("[")[0]
    if "*" in names:
        return f"-{name}" not in names
    return name in names


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if _is_slow(item):
            item.add_marker(pytest.mark.slow)
    # Benchmarks only when asked for by name: `-m slow` or `-m "not slow"` (which replace the
    # `-m 'not benchmark'` of pyproject's addopts) must not pull them in.
    if "benchmark" not in (config.getoption("markexpr") or ""):
        kept = [i for i in items if i.get_closest_marker("benchmark") is None]
        dropped = [i for i in items if i.get_closest_marker("benchmark") is not None]
        if dropped:
            config.hook.pytest_deselected(items=dropped)
            items[:] = kept


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    if "not slow" not in (config.getoption("markexpr") or ""):
        return
    long = sorted(((r.duration, r.nodeid) for r in terminalreporter.stats.get("passed", []) + terminalreporter.stats.get("failed", [])
                   if r.when == "call" and r.duration > FAST_TEST_LIMIT_S), reverse=True)
    for duration, nodeid in long:
        terminalreporter.write_line(f"fast tier: {nodeid} took {duration:.1f} s (> {FAST_TEST_LIMIT_S:g} s): "
                                    "mark it slow (tests/conftest.py SLOW_TESTS) or make it smaller")


# -- fixtures and helpers --------------------------------------------------------------------------


@pytest.fixture(autouse=True)
def _isolated_user_dirs(tmp_path_factory, monkeypatch):
    """Rerun's CLI and MuJoCo caches write under XDG dirs: keep them out of the user's home."""
    base = tmp_path_factory.getbasetemp()
    monkeypatch.setenv("XDG_CONFIG_HOME", str(base / "xdg_config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(base / "xdg_data"))
    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))


@pytest.fixture(scope="session")
def registry():
    from pgrc.plugins import load_registry

    return load_registry()


def command(name: str) -> list[str]:
    """An installed console script, preferably the one beside this interpreter."""
    beside = Path(sys.executable).parent / name
    found = str(beside) if beside.exists() else shutil.which(name)
    if found is None:
        pytest.fail(f"console script '{name}' not found: pip install -e .")
    return [found]


def hydra_run(run_dir: Path, overrides: list[str]) -> dict:
    """A run as ``pgrc OVERRIDES`` makes it, in this process: the config composed by Hydra from
    conf/ with ``overrides``, run into ``run_dir``, and the overrides saved where a Hydra job saves
    them (``.hydra/overrides.yaml``, which pgrc-compare groups by). Returns results.json's content,
    also for a run that stopped (its PgrcError is swallowed when results.json says why)."""
    import json

    import yaml
    from hydra import compose, initialize_config_module

    import pgrc.cli
    from pgrc.api import run_from_config
    from pgrc.errors import PgrcError

    pgrc.cli.register_configs()
    with initialize_config_module(pgrc.cli.CONFIG_MODULE, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    (run_dir / ".hydra").mkdir(parents=True, exist_ok=True)
    (run_dir / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(list(overrides)))
    try:
        run_from_config(cfg, run_dir)
    except PgrcError:
        if not (run_dir / "results.json").is_file():  # refused before running: the test's mistake
            raise
    return json.loads((run_dir / "results.json").read_text())


def installed_env(package: Path, tmp_path: Path) -> dict[str, str]:
    """An environment in which the plugin package at ``package`` is 'installed' for subprocesses.

    Installing it with pip would change the environment the other tests run in (and need a build
    backend); instead its source and a ``NAME-VERSION.dist-info`` made from its own pyproject.toml
    (METADATA, entry_points.txt) go on the ``PYTHONPATH`` — exactly what ``importlib.metadata``
    (and so pluggy's entry-point loading) reads after a ``pip install``.
    """
    project = tomllib.loads((package / "pyproject.toml").read_text())["project"]
    site = tmp_path / "site"
    dist = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    eps = project["entry-points"]["pgrc"]
    (dist / "entry_points.txt").write_text("[pgrc]\n" + "".join(f"{k} = {v}\n" for k, v in eps.items()))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(package), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env
