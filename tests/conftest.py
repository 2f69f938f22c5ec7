import os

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
