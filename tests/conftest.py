import os
import shutil
import sys
import tomllib
from pathlib import Path

import pytest

from pgrc.presets import strategies

PAPER = strategies("paper")  # conf/strategies/paper.yaml: S1..S5
UNUSED = {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]}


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
