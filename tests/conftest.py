import os

import pytest

PAPER = {
    "S1": ["fast_approach", "rotational_carry", "head_straight_kick"],
    "S2": ["fast_approach", "rotational_carry", "head_spanning_kick"],
    "S3": ["fast_approach", "gradual_reach", "lateral_head_kick"],
    "S4": ["aligning_approach", "gradual_reach", "head_straight_kick"],
    "S5": ["aligning_approach", "gradual_reach", "head_spanning_kick"],
}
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
