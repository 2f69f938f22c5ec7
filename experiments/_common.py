"""What several studies of experiments/ share (not a study: ``pgrc-bench --list`` skips files
whose name starts with ``_``).

A study imports it as ``from _common import ...``: a study runs as a script (``python
experiments/NAME.py`` or ``pgrc-bench NAME``, which runs that same command), so its own
directory is first on ``sys.path``. The landscape family is the other shared module
(``landscapes.py``, which is also a study: it prints the family's ground truth).

* the paper-protocol helpers of reproduce_paper.py, handover.py, learn_protocol.py,
  search_reference.py and relevance_learn.py: ``compose``, ``run_once``, ``Evaluate``,
  ``summarize``, ``start_values``, ``session_curve``, ``on_grid``, ``fmt``, ``WEIGHTS``;
* the landscape protocol of bench_landscapes.py and relevance_evidence.py: ``BUDGET_FACTOR``,
  ``EXPERIMENTS``, ``EPS``, ``ETA``, ``LAMBDA``;
* the gait walk of bench_world.py and measure_gait.py: ``walk``;
* the timed pgrc subprocess of bench_protocol.py and bench_rerun.py: ``timed_run``;
* the run comparison of check_resume.py and tests/test_resume.py: ``scrub``;
* the command line a study records in its JSON, without machine paths: ``command_line``.

The statistics (t quantiles, 95 % intervals, Wilcoxon) are the engine's: ``pgrc.stats``.
"""

from __future__ import annotations

import json
import math
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

EXPERIMENTS_DIR = Path(__file__).resolve().parent
CHECKOUT = EXPERIMENTS_DIR.parent

# -- the paper protocol (reproduce_paper.py and the studies built on it) ----------------------------

WEIGHTS = {"approach": 1.0, "control": 1.0, "kick": 1.0}  # eq. 2, unit weights (conf/fitness/paper.yaml)


def compose(overrides: list[str]):
    """The RunConfig that ``pgrc <overrides>`` would run (real Hydra composition of conf/)."""
    from hydra import compose as hydra_compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from pgrc.commands.run import CONFIG_MODULE, register_configs
    from pgrc.config import RunConfig
    from pgrc.learning.start import start_overrides

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        cfg = hydra_compose("config", overrides=start_overrides(overrides))
    GlobalHydra.instance().clear()
    obj = OmegaConf.to_object(cfg)
    assert isinstance(obj, RunConfig)
    return obj


def run_once(name: str, overrides: list[str], runs: Path, reuse: bool, edit=None) -> tuple[Path, dict[str, Any]]:
    """Run ``pgrc <overrides>`` into ``runs/name`` (rerun off, no progress lines); with ``reuse``,
    a finished run (its results.json there) is read instead."""
    from pgrc.api import run as run_config

    run_dir = runs / name
    res_path = run_dir / "results.json"
    cfg = compose(overrides)
    cfg.progress, cfg.sinks = False, [s for s in cfg.sinks if s != "rerun"]  # no recording
    if edit is not None:
        edit(cfg)
    if reuse and res_path.is_file():
        res = json.loads(res_path.read_text())
        _same_config(run_dir, res.get("config") or {}, cfg)
        return run_dir, res
    t0 = time.perf_counter()
    print(f"[{time.strftime('%H:%M:%S')}] {name}: pgrc {' '.join(overrides)}", flush=True)
    res = run_config(cfg, run_dir)
    print(f"    {time.perf_counter() - t0:.0f} s, best {res['best']['strategy']} {res['best']['fitness']:.3f}", flush=True)
    return run_dir, res


#: a run's configuration keys that no result depends on: where experiments run, what is shown and kept
NOT_RESULTS = ("evaluator", "sinks", "sink_options", "progress", "rerun")


def result_keys(plain: dict[str, Any]) -> dict[str, Any]:
    """A plain configuration (``pgrc.config.as_plain``) without the keys no result depends on."""
    return {k: v for k, v in plain.items() if k not in NOT_RESULTS}


def _same_config(run_dir: Path, saved: dict[str, Any], cfg) -> None:
    """A reused run must be the run asked for: its results.json's configuration equals ``cfg``'s
    (what a run does not depend on — its sinks, progress lines, evaluator — aside), else one line."""
    from pgrc.config import as_plain

    def differ(want: Any, have: Any, default: Any, key: str) -> str | None:
        if isinstance(want, dict) and isinstance(have, dict):
            default = default if isinstance(default, dict) else {}
            for k in want:  # an option newer than the saved run is not in it: the run had its default
                if (d := differ(want[k], have.get(k, default.get(k, want[k])), default.get(k), f"{key}.{k}" if key else k)):
                    return d
            return None
        return None if want == have else f"{key} ({have!r}, asked for {want!r})"

    from pgrc.config import RunConfig

    want = result_keys(as_plain(cfg))
    if (d := differ(want, saved, as_plain(RunConfig()), "")):
        raise SystemExit(f"--reuse: {run_dir} was made with another {d}; remove it or give another --out")


class Evaluate:
    """Run (chain, params, seed) experiments with pgrc's own runner, unit eq.-2 weights."""

    def __init__(self, scenario: str, options: dict[str, Any], workers: int) -> None:
        from pgrc.evaluation.evaluators import ProcessEvaluator, SerialEvaluator
        from pgrc.evaluation.experiment import RunnerSpec
        from pgrc.plugins import load_registry

        spec = RunnerSpec(scenario, dict(options))
        self.ev = ProcessEvaluator(spec, workers=workers) if workers > 1 else SerialEvaluator(spec, load_registry())

    def __call__(self, chain, params: dict[str, float], seeds) -> list[dict[str, Any]]:
        from pgrc.evaluation.experiment import Job

        outs = self.ev.run([Job(tuple(chain), dict(params), WEIGHTS, int(s)) for s in seeds])
        return [o.record() for o in outs]

    def close(self) -> None:
        self.ev.close()


def summarize(records: list[dict[str, Any]]) -> dict[str, float]:
    f = [r["fitness"] for r in records]
    term = lambda t: float(np.mean([(r["terms"] or {}).get(t) or 0.0 for r in records]))  # noqa: E731
    return {"F": float(np.mean(f)), "sd": float(np.std(f, ddof=1)) if len(f) > 1 else 0.0,
            "f_WG": term("approach"), "f_BC": term("control"), "f_BK": term("kick"),
            "goals": sum(bool((r.get("summary") or {}).get("goal")) for r in records), "n": len(records),
            "head": float(np.mean([bool((r.get("summary") or {}).get("head_strike")) for r in records]))}


def start_values(cfg, start: str) -> dict[str, float]:
    """The raw start point of a run of ``cfg`` with ``start.from=start`` (a learner's own resolution)."""
    from pgrc.learning.learner import Learner
    from pgrc.plugins import load_registry
    from pgrc.learning.start import StartConfig

    cfg.start = StartConfig(from_=start)
    learner = Learner(cfg, load_registry(), "/tmp/pgrc-unused-run-dir")
    try:
        return learner.space.as_dict(learner.x0)
    finally:
        learner.evaluator.close()


def session_curve(run_dir: Path, strategy: str, layers=(1, 2, 3)) -> tuple[np.ndarray, np.ndarray]:
    """(evaluations so far, center fitness) along a strategy's sessions, layer after layer."""
    from pgrc.runs.journal import read_jsonl

    iters = read_jsonl(run_dir / "iterations.jsonl")
    evals = read_jsonl(run_dir / "evaluations.jsonl")
    xs, ys, offset = [], [], 0
    for layer in layers:
        mine = [r for r in iters if r["layer"] == layer and strategy in r["strategies"]]
        first = next((e for e in evals if e["layer"] == layer and strategy in e["strategies"] and e["role"] == "center"
                      and e["iteration"] == 0), None)
        if first is None:
            continue
        xs.append(offset + 1)
        ys.append(first["fitness"])
        for r in mine:
            xs.append(offset + r["evaluations_used"])
            ys.append(r["center_fitness"])
        used = max([r["evaluations_used"] for r in mine] + [1])
        budget = max([r["budget"] for r in mine] + [used])
        offset += budget
    return np.array(xs, float), np.array(ys, float)


def on_grid(curves: list[tuple[np.ndarray, np.ndarray]], n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Step-hold each curve on a common grid of evaluation counts; rows = runs."""
    end = int(max(c[0][-1] for c in curves)) if n is None else n
    grid = np.arange(1, end + 1)
    rows = []
    for x, y in curves:
        idx = np.searchsorted(x, grid, side="right") - 1
        rows.append(np.where(idx >= 0, y[np.clip(idx, 0, len(y) - 1)], y[0]))
    return grid, np.array(rows)



def evaluations_earlier(means: dict, strategies: list[str], a: str = "pgrc", b: str = "pg") -> dict[str, float | None]:
    """Per strategy, how many layer-3 evaluations sooner ``a``'s mean curve reaches ``b``'s final value."""
    out = {}
    for s in strategies:
        if (a, s) not in means or (b, s) not in means:
            continue
        ga, ma = means[(a, s)]
        gb, mb = means[(b, s)]
        target = mb[-1]
        hit_a = next((int(g) for g, v in zip(ga, ma) if v >= target), None)
        hit_b = next((int(g) for g, v in zip(gb, mb) if v >= target), None)
        out[s] = None if hit_a is None or hit_b is None else hit_b - hit_a
    return out

def fmt(x, nd=3):
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


# -- the landscape protocol (bench_landscapes.py, relevance_evidence.py) ----------------------------

BUDGET_FACTOR = 10  # a budget of 10·k evaluations
EXPERIMENTS = 2  # experiments per evaluation
EPS, ETA, LAMBDA = 0.1, 3.0, 0.7  # PG's ε, η and p = max(2, round(λ·|J|)) policies

# -- the gait walk (bench_world.py, measure_gait.py) ------------------------------------------------

STARTUP = 0.5  # s of walking before a gait speed is measured


def walk(scenario, gait: dict[str, float], command, ticks: int, seed: int) -> tuple[float, float, float, bool]:
    """(forward m/s, left m/s in the start frame, turn rad/s, fell): the robot of ``scenario``
    walks with ``gait`` and the walk ``command`` (forward, left, turn) for ``ticks`` control ticks;
    the speeds are measured after the first ``STARTUP`` seconds. The caller converts its seconds
    into ticks (bench_world.py rounds, measure_gait.py truncates: 1.5 s is 188 ticks there, 187 here)."""
    from pgrc_plugins.soccer.world import CONTROL_DT

    world = scenario.reset_world({"gait": gait}, np.random.default_rng(seed))
    world.walk(*command)
    turned, last, start = 0.0, world.robot_pose()[2], None
    for k in range(ticks):
        world.tick()
        if k == int(STARTUP / CONTROL_DT):
            start = (*world.robot_pose()[:2], world.time, turned)
        h = world.robot_pose()[2]
        turned += math.atan2(math.sin(h - last), math.cos(h - last))
        last = h
        if world.fallen:
            return math.nan, math.nan, math.nan, True
    x0, y0, t0, a0 = start
    x, y, _ = world.robot_pose()
    dt = world.time - t0
    return (x - x0) / dt, (y - y0) / dt, (turned - a0) / dt, False


# -- a timed pgrc subprocess (bench_protocol.py, bench_rerun.py) ------------------------------------


def timed_run(cmd: list[str], env: dict[str, str]) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``cmd`` (output captured) and return it with its wall time and the CPU time (user +
    system) of every process it started and reaped."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return done, wall, cpu


# -- comparing two runs (check_resume.py, tests/test_resume.py) -------------------------------------

from pgrc.runs.records import RUN_VARIANT_KEYS as IGNORED, scrub  # noqa: E402,F401  (the journal digests cover wall times)


# -- provenance ------------------------------------------------------------------------------------


def portable(arg: str) -> str:
    """``arg`` without this machine's paths: a path inside the checkout relative to it, any other
    absolute path as ``…/`` and its last two parts (also after ``key=``)."""
    key, sep, value = arg.rpartition("=") if "=" in arg and not arg.startswith("/") else ("", "", arg)
    if not value.startswith("/"):
        return arg
    p = Path(value)
    try:
        short = str(p.resolve().relative_to(CHECKOUT))
    except ValueError:
        short = "…/" + "/".join(p.parts[-2:])
    return f"{key}{sep}{short}"


def command_line(script: str, argv: list[str] | None = None) -> str:
    """The command a study records in its JSON: ``experiments/<script>`` and its arguments
    (default ``sys.argv[1:]``), without machine paths (``portable``)."""
    args = sys.argv[1:] if argv is None else argv
    return " ".join([f"experiments/{script}", *(portable(a) for a in args)])


def default_out(name: str) -> Path:
    """Where a study writes its figures when not told: outputs/<name> under the current directory
    (outputs/ is ignored by git; a tracked file is written only when its path is given)."""
    return Path("outputs") / name

