"""How learnable the soccer world's kick is at a strategy's layer-3 start ⁰X, in one command.

    python experiments/kick_learnability.py --strategy S4          # the full study (a few minutes)
    python experiments/kick_learnability.py --strategy S1 --smoke  # tiny sizes, seconds
    python experiments/kick_learnability.py --strategy S4 --eps 0.1 --repeats 2   # PG's protocol

Every experiment runs the strategy's whole chain through pgrc's runner (``pgrc.evaluation.experiment``) from
⁰X (the groups' initial values, the paper's 24th kick parameter added), the approach and control
parameters fixed: on one seed the phases before the kick are the same for every kick point, so the
scenario's prefix cache restores them. F is eq. 2 with unit weights (layer 3's terms). Printed:

1. **Noise at ⁰X**: one experiment's F over ``--sd-seeds`` fresh seeds (mean, sd), and the kick's
   outcome classes — goal; head hit (a head geom struck hardest, the ball moved ≥ 5 cm, no goal);
   non-head strike; miss (the ball moved < 5 cm); no kick (a fall before it) — with their shares,
   their mean f_BK and the share of f_BK's variance that lies between the classes (the rest lies
   within them). A fitness that steps between classes has most of it between them.
2. **Noise-free neighbor jumps**: every noise source of ``attack_left`` at 0 (start jitter,
   friction, servo bias and noise), so F is a deterministic function of the kick. On ``--lines``
   lines through ⁰X (random unit directions in the normalized kick coordinates, fixed seeds),
   |F(x_{i+1}) − F(x_i)| between points 0.05 half-widths apart (a window's half-width is 0.5 in
   normalized units; ¼ ε at ε = 0.1·Δ), and |Δ| of the ball's launch velocity (its horizontal speed
   after the last control tick in which the robot pushed it), final travel and direction (its
   angle error to the goal, what f_BK's precision reads) between points 0.0025 half-widths apart:
   median per line. A smooth
   world gives small jumps at fine steps; contact chaos does not shrink with the step.
3. **Per-parameter effects at ε**: d_j = F(⁰X + ε e_j) − F(⁰X − ε e_j) on ``--t-seeds`` common seeds
   (the same seed on both sides), for each of the 23 kick parameters: mean d, its t = mean/se, and
   whether the parameter is **inert** (d exactly 0 on every seed: nothing the robot does reads it).
4. **PG's gradient at a protocol** (``--eps``, ``--repeats``, common random numbers on, p =
   round(0.7·24) policies): ``--iterations`` independent gradient estimates A at ⁰X (pgrc's own
   ``PG.ask``/``tell``), and per kick parameter the per-iteration z_j = mean(A_j)/sd(A_j): how far
   one iteration's component stands out of its own noise. |z| > 2 means one iteration gets the
   sign right nearly always.

The figures go to ``--out`` (default outputs/kick_learnability/) as ``<strategy>.json``. Workers
(``--workers``, default 2) each run whole seeds, so the prefix cache serves every kick of a seed.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from pgrc.evaluation.experiment import ExperimentRunner, Job, RunnerSpec
from pgrc.optimizers import PG
from pgrc.params import Parameter, ParameterGroup, ParameterSpace
from pgrc.presets import strategies
from pgrc.runs.records import experiment_seed

from pgrc.commands.bench import Study

STUDY = Study(
    doc="How learnable the kick is at a strategy's layer-3 start: gradient evidence and short PG runs",
    smoke=["--smoke", "--strategy", "S1", "--workers", "2"], expect="inert (d = 0 on every seed)",
    workers="--workers", out="--out",
)

UNUSED = {"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}  # the paper's θ_BK,24
WEIGHTS = {"approach": 1.0, "control": 1.0, "kick": 1.0}  # eq. 2, unit weights (conf/fitness/paper.yaml)
NOISE_FREE = {"robot_jitter": 0.0, "heading_jitter": 0.0, "ball_jitter": 0.0, "friction_noise": 0.0,
              "servo_bias": 0.0, "servo_noise": 0.0}
HALF_WIDTH = 0.5  # a window's half-width in normalized units
MISS_TRAVEL = 0.05  # m: a ball that moved less was not kicked
CLASSES = ("goal", "head hit", "non-head strike", "miss", "no kick")

#: (sd seeds, t seeds, lines, points per coarse line, points per fine line, PG iterations)
FULL = (200, 70, 4, 21, 11, 30)
SMOKE = (6, 3, 2, 5, 4, 2)


# -- the experiments (in workers) --------------------------------------------------------------

_RUNNERS: dict[bool, ExperimentRunner] = {}


def _runner(noise_free: bool) -> ExperimentRunner:
    if noise_free not in _RUNNERS:
        _RUNNERS[noise_free] = ExperimentRunner(RunnerSpec("attack_left", NOISE_FREE if noise_free else {}))
    return _RUNNERS[noise_free]


def _kick_figures(outcome) -> dict[str, Any]:
    """F, f_BK and what the kick did, from one experiment's outcome."""
    trace = outcome.trace
    kick = trace.phase("kick") if trace is not None else None
    data = kick.data if kick is not None and kick.outcome in ("done", "timeout") else None
    row = {"F": outcome.fitness, "f_BK": outcome.terms.get("kick", 0.0), "status": outcome.status}
    if data is None:
        row.update(travel=math.nan, launch=math.nan, direction=math.nan, goal=False, striker="", klass="no kick")
        return row
    travel, head = float(data["kick_travel"]), bool(data["head_strike"])
    klass = ("goal" if data["goal"] else "miss" if travel < MISS_TRAVEL
             else "head hit" if head else "non-head strike")
    row.update(travel=travel, launch=float(data["kick_launch_speed"]), goal=bool(data["goal"]),
               direction=math.degrees(float(data["kick_angle_error"])),
               striker=data.get("striker", ""), klass=klass)
    return row


def run_points(task: tuple[bool, tuple[str, ...], int, list[dict[str, float]]]) -> list[dict[str, Any]]:
    """Every point of ``task`` on one seed (one worker: the prefix is simulated once)."""
    noise_free, chain, seed, points = task
    runner = _runner(noise_free)
    return [_kick_figures(runner.run(Job(chain, point, WEIGHTS, seed))) for point in points]


# -- the study --------------------------------------------------------------------------------


class Study:
    """The strategy's chain, ⁰X and the kick's coordinates; ``run`` maps tasks over the workers."""

    def __init__(self, strategy: str, workers: int) -> None:
        from pgrc.plugins import load_registry

        registry = load_registry()
        self.chain = tuple(strategies("paper")[strategy])
        groups = [registry.group(g, "soccer") for g in ("gait", "control", "kick")]
        kick = groups[2]
        groups[2] = ParameterGroup(kick.name, kick.world, kick.parameters + (Parameter(**UNUSED),), kick.doc)
        self.space = ParameterSpace.from_groups(groups)
        self.x0 = self.space.init_unit()
        self.kick = [i for i, n in enumerate(self.space.names) if n.startswith("kick.") and n != "kick.unused"]
        self.kick_names = [self.space.names[i][5:] for i in self.kick]
        self.pool = ProcessPoolExecutor(workers) if workers > 1 else None

    def point(self, u: np.ndarray) -> dict[str, float]:
        return self.space.as_dict(np.clip(u, 0.0, 1.0))

    def run(self, tasks: list[tuple]) -> list[list[dict[str, Any]]]:
        tasks = [(nf, self.chain, seed, points) for nf, seed, points in tasks]
        return list(self.pool.map(run_points, tasks) if self.pool else map(run_points, tasks))

    def close(self) -> None:
        if self.pool:
            self.pool.shutdown()


def noise_at_start(study: Study, seeds: list[int]) -> dict[str, Any]:
    rows = [r[0] for r in study.run([(False, s, [study.point(study.x0)]) for s in seeds])]
    F = np.array([r["F"] for r in rows])
    fbk = np.array([r["f_BK"] for r in rows])
    classes = {}
    between = 0.0
    for c in CLASSES:
        vals = fbk[[r["klass"] == c for r in rows]]
        if vals.size:
            classes[c] = {"share": vals.size / len(rows), "f_BK": float(vals.mean())}
            between += vals.size * (vals.mean() - fbk.mean()) ** 2
    total = float(((fbk - fbk.mean()) ** 2).sum())
    return {"seeds": len(seeds), "F_mean": float(F.mean()), "F_sd": float(F.std(ddof=1)),
            "f_BK_mean": float(fbk.mean()), "f_BK_sd": float(fbk.std(ddof=1)), "classes": classes,
            "between_share": between / total if total > 0 else math.nan,
            "f_BK_in_0.7_0.9": int(((fbk > 0.7) & (fbk < 0.9)).sum())}


def directions(study: Study, n: int) -> list[np.ndarray]:
    out = []
    for i in range(n):
        d = np.zeros(len(study.x0))
        d[study.kick] = np.random.default_rng(1000 + i).normal(size=len(study.kick))
        out.append(d / np.linalg.norm(d))
    return out


def line_jumps(study: Study, lines: list[np.ndarray], points: int, step_half_widths: float, seed: int = 0) -> list[dict[str, Any]]:
    """Noise-free figures at ``points`` points ``step_half_widths`` apart along each line through ⁰X."""
    step = step_half_widths * HALF_WIDTH
    offsets = (np.arange(points) - (points - 1) / 2) * step
    tasks = [(True, seed, [study.point(study.x0 + t * d) for t in offsets]) for d in lines]
    out = []
    for rows in study.run(tasks):
        jump = lambda key: [abs(b[key] - a[key]) for a, b in zip(rows, rows[1:])]  # noqa: E731
        out.append({
            "F": jump("F"), "launch": jump("launch"), "travel": jump("travel"), "direction": jump("direction"),
            "strikers": sorted({r["striker"] for r in rows}), "goals": sum(r["goal"] for r in rows),
        })
    return out


def parameter_effects(study: Study, seeds: list[int], eps: float = 0.1) -> list[dict[str, Any]]:
    """d_j = F(⁰X + ε e_j) − F(⁰X − ε e_j) on common seeds, per kick parameter."""
    points = []
    for i in study.kick:
        for sign in (1, -1):
            u = study.x0.copy()
            u[i] += sign * eps
            points.append(study.point(u))
    results = study.run([(False, s, points) for s in seeds])
    out = []
    for k, name in enumerate(study.kick_names):
        d = np.array([rows[2 * k]["F"] - rows[2 * k + 1]["F"] for rows in results])
        se = d.std(ddof=1) / math.sqrt(d.size) if d.size > 1 else math.nan
        inert = bool(np.all(d == 0.0))
        t = 0.0 if inert else (d.mean() / se if se > 0 else math.inf * np.sign(d.mean()))
        out.append({"name": name, "mean": float(d.mean()), "t": float(t), "inert": inert})
    return out


def gradient_z(study: Study, iterations: int, eps: float, repeats: int) -> dict[str, Any]:
    """Per-iteration z of PG's gradient components at ⁰X (common random numbers on)."""
    learn = np.array([n.startswith("kick.") for n in study.space.names])
    estimates, tasks, asked = [], [], []
    for it in range(iterations):
        opt = PG(study.x0, np.full(len(study.x0), eps), learn, np.random.default_rng(it))
        policies = opt.ask()
        asked.append((opt, policies))
        for r in range(repeats):  # common random numbers: every policy of the iteration on these seeds
            tasks.append((False, experiment_seed(0, 3, 0, it, "policy", 0, r), [study.point(x) for x in policies]))
    results = study.run(tasks)
    for it, (opt, policies) in enumerate(asked):
        p = len(policies)
        per_repeat = results[it * repeats:(it + 1) * repeats]
        fit = [float(np.mean([rows[k]["F"] for rows in per_repeat])) for k in range(p)]
        estimates.append(opt.tell(policies, fit).gradient[study.kick])
    A = np.array(estimates)
    sd = A.std(axis=0, ddof=1) if iterations > 1 else np.full(A.shape[1], math.nan)
    z = np.where(sd > 0, A.mean(axis=0) / np.where(sd > 0, sd, 1.0), 0.0)
    return {"iterations": iterations, "eps": eps, "repeats": repeats, "policies": len(asked[0][1]),
            "z": dict(zip(study.kick_names, map(float, z)))}


# -- printing ---------------------------------------------------------------------------------


def median(values: list[float]) -> float:
    values = [v for v in values if not math.isnan(v)]
    return statistics.median(values) if values else math.nan


def report(strategy: str, noise: dict, coarse: list, fine: list, effects: list, grad: dict) -> None:
    print(f"== {strategy} at ⁰X ==")
    print(f"one experiment's F: mean {noise['F_mean']:.3f}, sd {noise['F_sd']:.3f} over {noise['seeds']} seeds; "
          f"f_BK mean {noise['f_BK_mean']:.3f}, sd {noise['f_BK_sd']:.3f}")
    for c, v in noise["classes"].items():
        print(f"  {c:16} {v['share']:6.1%}  f_BK {v['f_BK']:.3f}")
    print(f"  share of f_BK's variance between outcome classes: {noise['between_share']:.1%}; "
          f"experiments with 0.7 < f_BK < 0.9: {noise['f_BK_in_0.7_0.9']}")
    for i, (c, f) in enumerate(zip(coarse or [], fine or [])):
        if i == 0:
            print("noise-free neighbor jumps (median per line):")
        print(f"  line {i}: F at 0.05 hw {median(c['F']):.4f} (max {max(c['F']):.3f}, goals {c['goals']}, "
              f"strikers {','.join(c['strikers'])}); at 0.0025 hw: launch {median(f['launch']):.4f} m/s, "
              f"travel {median(f['travel']):.4f} m (max {max(f['travel']):.3f}), direction {median(f['direction']):.2f}° "
              f"(strikers {','.join(f['strikers'])})")
    if coarse:
        f_medians = ", ".join(f"{median(c['F']):.3f}" for c in coarse)
        travel_medians = ", ".join(f"{median(f['travel']):.3f}" for f in fine)
        print(f"  F at 0.05 hw, the lines' medians: {f_medians}; travel at 0.0025 hw: {travel_medians} m")
    strong = [e for e in effects if abs(e["t"]) > 3]
    inert = [e["name"] for e in effects if e["inert"]]
    print(f"per-parameter d = F(⁰X+εe_j) − F(⁰X−εe_j), ε = 0.1·Δ:")
    for e in sorted(effects, key=lambda e: -abs(e["t"])):
        print(f"  {e['name']:10} mean d {e['mean']:+.4f}  t {e['t']:+6.2f}{'  inert' if e['inert'] else ''}")
    print(f"  |t| > 3: {len(strong)} of {len(effects)} ({', '.join(e['name'] for e in strong) or 'none'})")
    print(f"  inert (d = 0 on every seed): {len(inert)} ({', '.join(inert) or 'none'})")
    if grad is not None:
        report_gradient(grad)


def report_gradient(grad: dict) -> None:
    z = grad["z"]
    big = [n for n, v in z.items() if abs(v) > 2]
    print(f"PG's gradient at ε {grad['eps']}, {grad['repeats']} experiments per policy, CRN on, "
          f"{grad['policies']} policies, {grad['iterations']} iterations: per-iteration z")
    print("  " + ", ".join(f"{n} {v:+.2f}" for n, v in sorted(z.items(), key=lambda kv: -abs(kv[1]))[:8]))
    print(f"  |z| > 2: {len(big)} of {len(z)} ({', '.join(big) or 'none'})")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--strategy", default="S4", choices=["S1", "S2", "S3", "S4", "S5"])
    ap.add_argument("--smoke", action="store_true", help="tiny sizes (seconds): keeps the script from rotting")
    ap.add_argument("--eps", type=float, default=0.1, help="PG's ε (fraction of Δ) for the gradient's z")
    ap.add_argument("--repeats", type=int, default=2, help="experiments per policy for the gradient's z")
    ap.add_argument("--iterations", type=int, default=None, help="gradient estimates (default 30; smoke 2)")
    ap.add_argument("--gradient-only", action="store_true", help="section 4 alone (compare protocols)")
    ap.add_argument("--effects-only", action="store_true", help="sections 1 and 3 alone (a start's noise and per-parameter t)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--first-seed", type=int, default=50_000, help="the fresh seeds of sections 1 and 3")
    ap.add_argument("--out", default="outputs/kick_learnability", help="directory of <strategy>.json")
    args = ap.parse_args(argv)
    if not 0 < args.eps <= 1:
        sys.exit(f"kick_learnability: --eps={args.eps} is invalid; valid: (0, 1]")
    if not 1 <= args.repeats <= 100 or not 1 <= args.workers <= 2:
        sys.exit("kick_learnability: --repeats must be in [1, 100], --workers in [1, 2]")
    sd_seeds, t_seeds, n_lines, coarse_pts, fine_pts, iterations = SMOKE if args.smoke else FULL
    iterations = args.iterations or iterations
    wall = time.perf_counter()
    study = Study(args.strategy, args.workers)
    try:
        if args.gradient_only:
            noise = coarse = fine = effects = None
        else:
            noise = noise_at_start(study, list(range(args.first_seed, args.first_seed + sd_seeds)))
            if args.effects_only:
                coarse = fine = None
            else:
                lines = directions(study, n_lines)
                coarse = line_jumps(study, lines, coarse_pts, 0.05)
                fine = line_jumps(study, lines, fine_pts, 0.0025)
            effects = parameter_effects(study, list(range(args.first_seed + 1000, args.first_seed + 1000 + t_seeds)))
        grad = None if args.effects_only else gradient_z(study, iterations, args.eps, args.repeats)
    finally:
        study.close()
    if args.gradient_only:
        report_gradient(grad)
    else:
        report(args.strategy, noise, coarse, fine, effects, grad)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / (f"{args.strategy}-gradient-eps{args.eps}-r{args.repeats}.json" if args.gradient_only else f"{args.strategy}.json")
    path.write_text(json.dumps({"strategy": args.strategy, "smoke": args.smoke, "noise": noise, "coarse": coarse,
                                "fine": fine, "effects": effects, "gradient": grad,
                                "wall_s": time.perf_counter() - wall}, indent=1))
    print(f"({time.perf_counter() - wall:.0f} s wall, {args.workers} workers; wrote {path})")


if __name__ == "__main__":
    main()
