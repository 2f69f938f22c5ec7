"""Every experiments/ script runs with tiny arguments, prints its figures, and writes nothing into
the source tree (slow tier: each is a subprocess, most step the MuJoCo world).

The scripts measure; these tests only keep them from rotting. A new script gets one line in
``SMOKE`` (its tiny arguments and a word its output must contain);
``test_every_script_has_a_smoke_test`` fails until it has one.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"

#: script -> (tiny arguments, text its stdout must contain). Seconds each on 2 idle cores.
SMOKE: dict[str, tuple[list[str], str]] = {
    # bench_evaluators.py and check_resume.py also have tests of their own (test_evaluators, test_resume)
    "bench_evaluators.py": (["--tiny", "--no-ray"], "| serial"),
    "bench_landscapes.py": (["--seeds", "1", "--landscapes", "sep50-far", "--rows", "pg", "pgrc"], "sep50-far"),
    "bench_optimizers.py": (["--seeds", "1", "--variants", "pg"], "final/opt"),
    "bench_selection.py": (["--seeds", "1", "--budget-factor", "2", "--estimates", "2"], "optimism"),
    "bench_crn.py": (["--estimates", "2"], "pairwise cosine"),
    "bench_protocol.py": (["--tiny", "--before", "pgrc", "--after", "pgrc"], "speedup"),
    "bench_rerun.py": (["--repeats", "1", "scenario=synthetic", "budget.factor=2", "final.repeats=1"], "overhead"),
    "bench_world.py": (["--tiny"], "real-time factor"),  # --tiny writes no experiments/results/ file
    "check_resume.py": (["--tiny", "--points", "1"], "resumed runs identical"),
    "handover.py": (["--seeds", "1", "--budget-factor", "1.2", "--final-repeats", "2", "--repeats", "1",
                     "--workers", "1"], "last session started from ⁰X"),  # cwd: the test's directory
    "kick_learnability.py": (["--smoke", "--strategy", "S1", "--workers", "1"], "inert (d = 0 on every seed)"),
    "landscapes.py": ([], "heavy50-far"),
    "learn_protocol.py": (["--seeds", "1", "--budget-factor", "1.5", "--final-repeats", "1", "--workers", "1"],
                          "(strategy, seed) pairs"),  # the family's ground truth
    "layer1_learning.py": (["--budget-factor", "1", "--fresh", "1", "--repeats", "1", "--workers", "1"], "f_WG default"),
    "measure_gait.py": (["--seeds", "1", "--seconds", "1"], "fast_approach"),
    "measure_strategies.py": (["--seeds", "1"], "S5"),
    "synthetic_unread.py": (["--seeds", "1", "--factor", "2", "--rows", "pg", "pgrc"], "unread frozen"),
    "search_reference.py": (["--budget-factor", "0.7", "--fresh", "1", "--workers", "1"], "KICK_REFERENCE_DEG"),
    "relevance_learn.py": (["--smoke", "--workers", "1", "--runs", "outputs/relevance_learn"], "gain over the transferred start"),
    "relevance_evidence.py": (["--seeds", "1", "--landscapes", "chain25-far"], "strong: median abs t"),
    "render_scene.py": ([], "wrote outputs/scene.png"),  # the default path: never a tracked file
}
#: scripts whose tiny mode has a test of its own (it needs paths of the test's temporary directory)
OWN_TEST = {"reproduce_paper.py": "tests/test_reproduce_paper.py"}
TIMEOUT_S = 900  # a loaded 2-core machine runs these many times slower than an idle one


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


def test_every_script_has_a_smoke_test():
    scripts = sorted(p.name for p in EXPERIMENTS.glob("*.py") if not p.name.startswith("_"))
    missing = [s for s in scripts if s not in SMOKE and s not in OWN_TEST]
    assert not missing, f"experiments/ scripts without tiny arguments in SMOKE ({__file__}): {missing}"


@pytest.mark.parametrize("script", sorted(SMOKE))
def test_script_runs_with_tiny_arguments(script, tmp_path):
    args, expected = SMOKE[script]
    env = dict(os.environ, PYTHONHASHSEED="0", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"),
               PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    before = source_tree_state()
    done = subprocess.run([sys.executable, str(EXPERIMENTS / script), *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, f"{script} {' '.join(args)} failed:\n{done.stderr[-3000:]}"
    assert expected in done.stdout, done.stdout[-3000:]
    changed = [p for p, t in source_tree_state().items() if before.get(p) != t]
    assert not changed, f"{script} wrote into the source tree: {changed}"


def test_render_scene_writes_a_png_where_it_is_told(tmp_path):
    out = tmp_path / "pictures" / "scene.png"
    done = subprocess.run([sys.executable, str(EXPERIMENTS / "render_scene.py"), "--out", str(out)], cwd=tmp_path,
                          env=dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")),
                          capture_output=True, text=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr[-3000:]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "outputs").exists()
