"""Every study of experiments/ runs as ``pgrc-bench NAME --smoke``, prints its figures, and writes
nothing into the source tree (slow tier: each is a subprocess, most step the MuJoCo world).

The studies measure; these tests only keep them from rotting. A study declares its tiny
arguments and a word its output must contain in its ``STUDY = Study(smoke=[...], expect=...)``
(docs/studies.md); ``test_every_study_declares_its_smoke_run`` fails until it does.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pgrc.commands.bench import studies

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
STUDIES = studies(EXPERIMENTS)
#: studies whose smoke run has a test of its own (it checks the files written in the test's directory)
OWN_TEST = {"reproduce_paper": "tests/test_reproduce_paper.py",
            "render_scene": "test_render_scene_writes_a_png_where_it_is_told, below"}
TIMEOUT_S = 900  # a loaded 2-core machine runs these many times slower than an idle one
#: studies whose smoke runs make the same learning run — ``learn-pg-s0``: experiment=learn, PG,
#: budget.factor 1.2, final.repeats 1 (first_try's "new" arm, learn_protocol's run, relevance_learn's
#: PG arm) — run in one directory with one runs directory (their own arguments after ``--``): the
#: first to run makes it, the others read it as their ``--reuse`` does (which checks the run's
#: config is the one asked for). Each still makes it alone when it runs alone.
RUNS = "outputs/learn_runs"
SHARED_RUNS = {"first_try": ["--runs", RUNS], "learn_protocol": ["--out", RUNS, "--reuse"],
               "relevance_learn": ["--runs", RUNS]}


def source_tree_state() -> dict[str, float]:
    """mtime of every file of the checkout outside .git, caches and run outputs."""
    skip = {".git", "__pycache__", "outputs", "multirun", ".pytest_cache"}
    state = {}
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in skip and not d.endswith(".egg-info")]
        for f in filenames:
            path = os.path.join(dirpath, f)
            state[path] = os.stat(path).st_mtime_ns
    return state


def environment() -> dict[str, str]:
    return dict(os.environ, PYTHONHASHSEED="0", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"),
                PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))


def pgrc_bench(env: dict[str, str]) -> str:
    exe = shutil.which("pgrc-bench", path=env["PATH"])
    assert exe, "pgrc-bench is not installed (pip install -e .)"
    return exe


def test_every_study_declares_its_smoke_run():
    missing = [name for name, (_, s) in STUDIES.items() if s is None or not s.expect]
    assert not missing, f"experiments/ studies without STUDY = Study(smoke=..., expect=...): {missing}"


@pytest.fixture(scope="module")
def shared_runs(tmp_path_factory) -> Path:
    """The working directory of the studies of ``SHARED_RUNS``."""
    return tmp_path_factory.mktemp("learn_runs")


@pytest.mark.parametrize("name", sorted(n for n in STUDIES if n not in OWN_TEST))
def test_study_runs_with_its_smoke_arguments(name, tmp_path, request):
    env = environment()
    extra = ["--", *SHARED_RUNS[name]] if name in SHARED_RUNS else []
    if name in SHARED_RUNS:
        tmp_path = request.getfixturevalue("shared_runs")
    before = source_tree_state()
    done = subprocess.run([pgrc_bench(env), name, "--smoke", *extra], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, f"pgrc-bench {name} --smoke failed:\n{done.stderr[-3000:]}"
    assert STUDIES[name][1].expect in done.stdout, done.stdout[-3000:]
    changed = [p for p, t in source_tree_state().items() if before.get(p) != t]
    assert not changed, f"{name} wrote into the source tree: {changed}"
    record = json.loads((tmp_path / "outputs" / "bench" / name / "run.json").read_text())
    assert record["status"] == 0 and record["command"].startswith(f"python experiments/{name}.py")
    assert (tmp_path / "outputs" / "bench" / name / "stdout.txt").read_text() == done.stdout


def test_render_scene_writes_a_png_where_it_is_told(tmp_path):
    out = tmp_path / "pictures" / "scene.png"
    done = subprocess.run([sys.executable, str(EXPERIMENTS / "render_scene.py"), "--out", str(out)], cwd=tmp_path,
                          env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")),
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr[-3000:]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "outputs").exists()
