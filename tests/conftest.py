"""Shared fixtures, and the two test tiers.

* fast: ``python -m pytest -m "not slow"`` — synthetic and unit tests, in process; the target
  is under 45 s on 2 cores.
* slow: ``python -m pytest -m slow`` — the MuJoCo soccer world, and tests that start
  subprocesses (console scripts, process-pool evaluators, a Rerun server, experiments/ scripts).
* ``python -m pytest`` runs both. Studies and benchmarks live in experiments/, not here; their
  ``--smoke`` runs are tests (test_experiments_smoke.py).

A test is slow when it carries ``@pytest.mark.slow`` or its module sets
``pytestmark = pytest.mark.slow`` (with a comment saying why): a new test that needs the soccer
world or a subprocess carries it. At the end of a run that excludes slow tests, any test over
``FAST_TEST_LIMIT_S`` is named, so the fast tier stays fast — for a developer who asks
(``PGRC_SLOW_TESTS=1``) and under CI (``CI`` set): a newcomer's run prints nothing of it.

MuJoCo picks its OpenGL backend when it is first imported, and a test module imports it while
the suite is collected: ``MUJOCO_GL`` is set here, before any test module is imported (EGL, which
renders offscreen with no display and no GPU; ``MUJOCO_GL=osmesa`` where only OSMesa is installed).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before any module imports mujoco (collection imports test modules)

import shutil  # noqa: E402
import sys  # noqa: E402
import tomllib  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from pgrc.presets import strategies  # noqa: E402

PAPER = strategies("paper")  # conf/strategies/paper.yaml: S1..S5
UNUSED = {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]}

# -- the tiers -------------------------------------------------------------------------------------

FAST_TEST_LIMIT_S = 5.0  # wall seconds: on a loaded machine this names tests that are merely waiting


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    if "not slow" not in (config.getoption("markexpr") or ""):
        return
    if not (os.environ.get("PGRC_SLOW_TESTS") or os.environ.get("CI")):
        return  # a developer's check, not a newcomer's: PGRC_SLOW_TESTS=1 (or CI) asks for it
    long = sorted(((r.duration, r.nodeid) for r in terminalreporter.stats.get("passed", []) + terminalreporter.stats.get("failed", [])
                   if r.when == "call" and r.duration > FAST_TEST_LIMIT_S), reverse=True)
    for duration, nodeid in long:
        terminalreporter.write_line(f"fast tier: {nodeid} took {duration:.1f} s (> {FAST_TEST_LIMIT_S:g} s): "
                                    "mark it @pytest.mark.slow or make it smaller")


# -- fixtures and helpers --------------------------------------------------------------------------


@pytest.fixture(autouse=True)
def _isolated_user_dirs(tmp_path_factory, monkeypatch):
    """Rerun's CLI and MuJoCo caches write under XDG dirs: keep them out of the user's home."""
    base = tmp_path_factory.getbasetemp()
    monkeypatch.setenv("XDG_CONFIG_HOME", str(base / "xdg_config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(base / "xdg_data"))


@pytest.fixture(scope="session")
def registry():
    from pgrc.plugins import load_registry

    return load_registry()


@pytest.fixture(scope="session")
def forked():
    """``forked(*PATHS)``: a server of pgrc's console scripts whose PYTHONPATH starts with PATHS,
    forking one process a command from a process that imported them (tests/forked.py); its
    ``run(script, args, cwd=..., env=..., timeout=...)`` answers as ``subprocess.run`` does."""
    from forked import Scripts

    servers: dict[tuple[str, ...], Scripts] = {}

    def server(*pythonpath) -> Scripts:
        key = tuple(map(str, pythonpath))
        if key not in servers:
            servers[key] = Scripts(list(key))
        return servers[key]

    yield server
    for s in servers.values():
        s.close()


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

    import pgrc.commands.run
    from pgrc.api import run_from_config
    from pgrc.errors import PgrcError

    pgrc.commands.run.register_configs()
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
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
