"""Speed of the MuJoCo soccer world, and the behavior check that goes with every speed change.

    python experiments/bench_world.py                          # speed of the default settings
    python experiments/bench_world.py --compare reference      # old and new side by side + behavior check
    python experiments/bench_world.py --compare probe=python,coast=world   # any settings vs the default
    python experiments/bench_world.py --new timestep=0.004 --compare default
    python experiments/bench_world.py --tiny                   # smoke test (seconds)
    python experiments/bench_world.py --workers 200 --scaling 3   # 2-worker scaling alone, beside its ceiling

A *setting* is a ``SceneOptions`` of the soccer world (docs/reports/speed.md): ``default`` (the fast
path, what ``AttackLeft`` uses) or ``reference`` (every choice as before the speed work:
``field.REFERENCE_SPEED``), then comma-separated ``key=value`` changes of the
``SpeedSettings`` fields (``probe``, ``settle``, ``coast``) or of ``timestep``, ``impratio``,
``tolerance``. ``--new`` is the setting under test (default ``default``), ``--compare`` the one
it is checked against. Both run in the same process, interleaved seed by seed.

Speed, per setting (full ``--strategy`` chains, S4 by default, ``--experiments`` seeds):

- wall time per experiment, experiment seconds per wall second on one core (the real-time
  factor: the settle counts as simulated even when restored), physics steps per second;
- the share of the wall time spent outside ``mj_step`` (MuJoCo's own step timer), and the
  throughput against raw ``mj_step`` replaying exactly the same steps with the recorded
  controls (no Python per tick): replay time / experiment time;
- raw ``mj_step`` steps/s standing on fixed controls;
- evaluations/s with 1 and 2 worker processes (``--workers``) and the speedup; with
  ``--scaling ROUNDS``, only that, alternated, beside the same rates of raw physics (each task
  ``RAW_STEPS`` mj_step of a standing robot, no Python per tick): the 2-worker scaling this
  machine allows at all.

Behavior, per setting (``--seeds`` seeds, 20 by default), each a mean over seeds:

- gait forward, sideways and turn speeds (4 s per command, measured after 0.5 s) and falls;
- B1 and B2 time to the ball;
- each strategy's F = f_WG + f_BC + f_BK and its terms with the start parameters, kick travel
  and angle error, falls.

A figure passes when |new − old| ≤ max(5 % of |old|, 2·SE), SE = √((σ_old² + σ_new²)/n) the
seed-to-seed standard error of the difference of the two means. The figures go to ``--out``
(JSON, default outputs/bench_world.json; experiments/results/bench_world.json is the one docs/reports/speed.md quotes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pickle
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import mujoco
import numpy as np

from pgrc.params import ParameterSpace, split_groups
from pgrc.presets import strategy_behaviors
from pgrc_plugins.behaviors.soccer.approach import AligningApproach, FastApproach
from pgrc_plugins.fitness.soccer.approach import ApproachTerm
from pgrc_plugins.fitness.soccer.control import ControlTerm
from pgrc_plugins.fitness.soccer.kick import KickTerm
from pgrc_plugins.soccer.field import REFERENCE_SPEED, SceneOptions, SpeedSettings
from pgrc_plugins.soccer.gait import GAIT_GROUP
from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.world import CONTROL_DT, SoccerWorld

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
from _common import command_line, walk  # noqa: E402

STUDY = Study(
    doc="Speed of the MuJoCo soccer world, and the behavior check that goes with every speed change",
    smoke=["--tiny"], expect="real-time factor", seeds="--seeds", out="--out", out_file="bench_world.json",
)

STRATEGIES = strategy_behaviors("soccer")
COMMANDS = {"forward": ((1, 0, 0), 0), "sideways": ((0, 1, 0), 1), "turn": ((0, 0, 1), 2)}
RESULTS = Path("outputs") / "bench_world.json"  # under the current directory: never a tracked file unless --out says so


# -- settings ------------------------------------------------------------------------------------


def parse_setting(spec: str) -> SceneOptions:
    """``default`` | ``reference``, then ``,key=value`` changes (module docstring)."""
    tokens = [t.strip() for t in spec.split(",") if t.strip()]
    scene = SceneOptions()
    if tokens and tokens[0] in ("default", "reference"):
        if tokens.pop(0) == "reference":
            scene = dataclasses.replace(scene, speed=REFERENCE_SPEED)
    speed_keys = {f.name for f in dataclasses.fields(SpeedSettings)}
    for token in tokens:
        key, sep, value = token.partition("=")
        if not sep:
            sys.exit(f"bench_world: setting {token!r} is not key=value (or default / reference)")
        if key in speed_keys:
            scene = dataclasses.replace(scene, speed=dataclasses.replace(scene.speed, **{key: value}))
        elif key in ("timestep", "impratio", "tolerance"):
            scene = dataclasses.replace(scene, **{key: float(value)})
        else:
            sys.exit(f"bench_world: unknown setting key {key!r}; known: {', '.join(sorted(speed_keys))}, timestep, impratio, tolerance")
    return scene


def describe(scene: SceneOptions) -> dict:
    return {**dataclasses.asdict(scene.speed), "timestep": scene.timestep, "impratio": scene.impratio, "tolerance": scene.tolerance}


def scenario_for(scene: SceneOptions) -> AttackLeft:
    """``attack_left`` with the default options, its world built with ``scene``."""
    scenario = AttackLeft()
    scenario.scene = dataclasses.replace(scene, field=scenario.scene.field)
    return scenario


def start_params() -> dict[str, dict[str, float]]:
    space = ParameterSpace.from_groups([GAIT_GROUP, CONTROL_GROUP, KICK_GROUP])
    return split_groups(space.as_dict(space.init_unit()))


# -- speed ---------------------------------------------------------------------------------------


class StepLog:
    """Records, on one world, every physics step an experiment makes (state breaks, controls per
    tick, probe ticks, ball coasts) so that ``replay`` can redo exactly those steps without Python
    per tick. Recording costs time: only a second, identical run of a seed is recorded."""

    def __init__(self, world: SoccerWorld) -> None:
        self.world, self.segments = world, []
        self._tick, self._coast = world.tick, world.coast_ball
        self._spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._last: np.ndarray | None = None
        world.tick, world.coast_ball = self.tick, self.coast_ball

    def detach(self) -> None:
        del self.world.tick, self.world.coast_ball

    def _state(self) -> np.ndarray:
        m, d = self.world.model, self.world.data
        out = np.empty(mujoco.mj_stateSize(m, self._spec))
        mujoco.mj_getState(m, d, out, self._spec)
        return out

    def tick(self) -> bool:
        state = self._state()
        if self._last is None or not np.array_equal(state, self._last) or self.segments[-1][0] != "world":
            self.segments.append(("world", state, [], []))
        probe = self.world.probing_ball
        ended = self._tick()
        _, _, ctrls, probes = self.segments[-1]
        ctrls.append(self.world.data.ctrl.copy())
        probes.append(probe)
        self._last = self._state()
        return ended

    def coast_ball(self, after_tick, max_ticks: int) -> int:
        d, a, v = self.world.data, self.world.ball_qpos, self.world.ball_qvel
        start = (d.qpos[a : a + 7].copy(), d.qvel[v : v + 6].copy(), d.qacc_warmstart[v : v + 6].copy(), d.time)
        ticks = self._coast(after_tick, max_ticks)
        self.segments.append(("coast", start, ticks, None))
        self._last = None
        return ticks

    def replay(self) -> tuple[float, int]:
        """(CPU s, physics steps) of redoing the recorded steps: raw mj_step with the controls."""
        w = self.world
        m, d = w.model, w.data
        bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        wall, steps = 0.0, 0
        for kind, start, a, b in self.segments:
            if kind == "world":
                mujoco.mj_setState(m, d, start, self._spec)
                t = time.process_time()
                for ctrl, probe in zip(a, b):
                    d.ctrl[:] = ctrl
                    if probe:  # the probe's four single steps (sensors on for the sensor probe)
                        m.opt.disableflags &= ~bit
                        for _ in range(w.substeps):
                            mujoco.mj_step(m, d)
                        m.opt.disableflags |= bit
                    else:
                        mujoco.mj_step(m, d, nstep=w.substeps)
                wall += time.process_time() - t
                steps += w.substeps * len(a)
            else:
                bm, bd = w._coast
                qpos, qvel, warm, t0 = start
                mujoco.mj_resetData(bm, bd)
                bd.qpos[:7], bd.qvel[:6], bd.qacc_warmstart[:6], bd.time = qpos, qvel, warm, t0
                t = time.process_time()
                for _ in range(a):
                    mujoco.mj_step(bm, bd, nstep=w.substeps)
                wall += time.process_time() - t
        return wall, steps


def step_time(world: SoccerWorld) -> float:
    """MuJoCo's own timer of mj_step since the world's last reset (the coast model's included)."""
    total = world.data.timer[int(mujoco.mjtTimer.mjTIMER_STEP)].duration
    if world._coast is not None:
        total += world._coast[1].timer[int(mujoco.mjtTimer.mjTIMER_STEP)].duration
    return total


def experiment_speed(scenarios: dict[str, AttackLeft], chain, params, seeds) -> dict[str, dict]:
    """Per setting: wall, experiment seconds, steps, mj_step share, replay ratio over ``seeds``,
    the settings interleaved seed by seed (each scenario warmed up first)."""
    acc = {k: {"wall": 0.0, "cpu": 0.0, "sim": 0.0, "mj_step": 0.0, "replay": 0.0, "steps": 0, "n": 0} for k in scenarios}
    for k, sc in scenarios.items():
        sc.run(chain, params, np.random.default_rng(10_000))  # builds the world, fills the caches
    for seed in seeds:
        for k, sc in scenarios.items():
            t, c = time.perf_counter(), time.process_time()
            trace = sc.run(chain, params, np.random.default_rng(seed))
            a = acc[k]
            a["cpu"] += time.process_time() - c
            a["wall"] += time.perf_counter() - t
            a["sim"] += trace.sim_time + sc.options.settle
            a["mj_step"] += step_time(sc._world)
            sc.clear_prefix_cache()  # the recorded run must simulate what the timed run simulated
            log = StepLog(sc._world)
            sc.run(chain, params, np.random.default_rng(seed))  # the same experiment, recorded
            log.detach()
            sc.clear_prefix_cache()  # recycles the snapshots' MjData, as the cache's evictions do in learning
            replay, steps = log.replay()
            a["replay"] += replay
            a["steps"] += steps
            a["n"] += 1
    out = {}
    for k, a in acc.items():
        out[k] = {
            "experiments": a["n"],
            "wall_per_experiment_s": a["wall"] / a["n"],
            "cpu_per_experiment_s": a["cpu"] / a["n"],
            "sim_per_experiment_s": a["sim"] / a["n"],
            "physics_steps_per_experiment": a["steps"] / a["n"],
            "real_time_factor": a["sim"] / a["wall"],
            "real_time_factor_cpu": a["sim"] / a["cpu"],
            "steps_per_s": a["steps"] / a["cpu"],
            "share_outside_mj_step": 1.0 - a["mj_step"] / a["wall"],
            "throughput_vs_replay": a["replay"] / a["cpu"],
            "replay_steps_per_s": a["steps"] / a["replay"],
        }
    return out


def raw_fixed_controls(scene: SceneOptions, seconds: float) -> float:
    """mj_step steps/s with the robot standing on constant servo targets."""
    world = SoccerWorld(scene)
    world.reset()
    m, d = world.model, world.data
    n = int(seconds / m.opt.timestep)
    t = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    return n / (time.perf_counter() - t)


_WORKER: tuple | None = None


def init_worker(payload: bytes) -> None:
    """Unpickle the scenario and run one experiment: the world is built and warm before timing."""
    global _WORKER
    _WORKER = pickle.loads(payload)
    one_experiment(10_000)


def one_experiment(seed: int) -> float:
    scenario, chain, params = _WORKER
    return scenario.run(chain, params, np.random.default_rng(seed)).sim_time


_RAW: tuple | None = None
RAW_STEPS = 2_900  # about the physics steps of one S4 experiment (the speed table's "steps of the whole world")


def init_raw_worker(payload: bytes) -> None:
    """A world standing on constant servo targets: the physics alone, no Python per tick."""
    global _RAW
    world = SoccerWorld(pickle.loads(payload))
    world.reset()
    _RAW = (world.model, world.data, mujoco.MjData(world.model))
    mujoco.mj_copyData(_RAW[2], world.model, world.data)
    raw_experiment(0)


def raw_experiment(seed: int) -> int:
    m, d, start = _RAW
    mujoco.mj_copyData(d, m, start)
    mujoco.mj_step(m, d, RAW_STEPS)
    return seed


def raw_per_second(scene: SceneOptions, workers: int, n: int) -> float:
    """Raw physics "experiments" (``RAW_STEPS`` mj_step each) per second with ``workers`` processes:
    the ceiling of the 2-worker scaling on this machine, with no Python per tick to share."""
    with ProcessPoolExecutor(max_workers=workers, initializer=init_raw_worker,
                             initargs=(pickle.dumps(scene),)) as pool:
        list(pool.map(raw_experiment, range(2 * workers)))
        t = time.perf_counter()
        list(pool.map(raw_experiment, range(n)))
        return n / (time.perf_counter() - t)


def evaluations_per_second(payload: bytes, workers: int, n: int) -> float:
    with ProcessPoolExecutor(max_workers=workers, initializer=init_worker, initargs=(payload,)) as pool:
        list(pool.map(one_experiment, range(20_000, 20_000 + 2 * workers)))  # every worker started (init_worker warms it)
        t = time.perf_counter()
        list(pool.map(one_experiment, range(30_000, 30_000 + n)))
        return n / (time.perf_counter() - t)


# -- behavior ------------------------------------------------------------------------------------


def behavior(scenario: AttackLeft, params, seeds, seconds: float) -> dict[str, list[float]]:
    """{figure: per-seed values} of one setting (NaN where a seed has no value)."""
    rows: dict[str, list[float]] = {}
    add = lambda key, value: rows.setdefault(key, []).append(float(value))  # noqa: E731
    for label, (command, col) in COMMANDS.items():
        for seed in seeds:
            r = walk(scenario, start_params()["gait"], command, int(round(seconds / CONTROL_DT)), seed)
            add(f"gait {label} ({'rad/s' if col == 2 else 'm/s'})", r[col])
            add("gait falls", r[3])
    for b in (FastApproach, AligningApproach):
        for seed in seeds:
            p = scenario.run([b()], params, np.random.default_rng(seed)).phases[0]
            add(f"{'B1' if b is FastApproach else 'B2'} time to ball (s)", p.end_time - p.start_time if p.outcome == "done" else math.nan)
            add(f"{'B1' if b is FastApproach else 'B2'} reached", p.outcome == "done")
    for name, chain in STRATEGIES.items():
        for seed in seeds:
            trace = scenario.run(chain, params, np.random.default_rng(seed))
            terms = [ApproachTerm().score(trace), ControlTerm().score(trace), KickTerm().score(trace)]
            add(f"{name} F", sum(terms))
            for label, v in zip(("f_WG", "f_BC", "f_BK"), terms):
                add(f"{name} {label}", v)
            kick = trace.phase("kick")
            k = kick.data if kick is not None and kick.outcome in ("done", "timeout") else {}
            add(f"{name} kick travel (m)", k.get("kick_travel", math.nan))
            add(f"{name} kick angle (deg)", math.degrees(k.get("kick_angle_error", math.nan)))
            add(f"{name} head strikes", bool(k.get("head_strike", False)))
            add(f"{name} falls", trace.data.get("summary", {}).get("fell", False))
    return rows


def stats(values: list[float]) -> tuple[float, float, int]:
    v = np.array([x for x in values if not math.isnan(x)])
    return (float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0, len(v)) if len(v) else (math.nan, 0.0, 0)


def check(old: list[float], new: list[float]) -> dict:
    (mo, so, no), (mn, sn, nn) = stats(old), stats(new)
    se = math.sqrt(so**2 / max(no, 1) + sn**2 / max(nn, 1))
    tol = max(0.05 * abs(mo), 2.0 * se) if not math.isnan(mo) else 0.0
    ok = (math.isnan(mo) and math.isnan(mn)) or abs(mn - mo) <= tol + 1e-12
    return {"old": mo, "new": mn, "old_std": so, "new_std": sn, "tolerance": tol, "ok": bool(ok)}


# -- main ----------------------------------------------------------------------------------------


def settings_of(args) -> dict[str, SceneOptions]:
    """{"old": --compare (if given), "new": --new}, in that order."""
    new = {"new": parse_setting(args.new)}
    return new if args.compare is None else {"old": parse_setting(args.compare), **new}


def scaling(args) -> None:
    """2-worker scaling alone: 1 and 2 worker processes alternated, ``args.scaling`` rounds per setting."""
    settings = settings_of(args)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {args.workers} {args.strategy} "
          f"experiments per rate")
    chain, params = STRATEGIES[args.strategy], start_params()
    for k, s in settings.items():
        payload = pickle.dumps((scenario_for(s), chain, params))
        for _ in range(args.scaling):
            e1 = evaluations_per_second(payload, 1, args.workers)
            e2 = evaluations_per_second(payload, 2, args.workers)
            r1 = raw_per_second(s, 1, args.workers)
            r2 = raw_per_second(s, 2, args.workers)
            print(f"{k:4s} {args.new if k == 'new' else args.compare}: 1 worker {e1:.2f}/s, 2 workers {e2:.2f}/s: "
                  f"{e2 / e1:.2f}×; raw physics ({RAW_STEPS} steps standing) {r1:.2f}/s → {r2:.2f}/s: "
                  f"{r2 / r1:.2f}× (the machine's ceiling)", flush=True)
    print(f"load average after {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--new", default="default", help="the setting under test (default: default)")
    ap.add_argument("--compare", default=None, metavar="REF", help="the setting to check against (e.g. reference)")
    ap.add_argument("--experiments", type=int, default=20, help="full chains per setting for the speed figures")
    ap.add_argument("--strategy", default="S4", help="the chain of the speed figures (default S4)")
    ap.add_argument("--seeds", type=int, default=20, help="seeds per behavior figure")
    ap.add_argument("--first-seed", type=int, default=0, help="first seed of the behavior figures (default 0)")
    ap.add_argument("--seconds", type=float, default=4.0, help="walking time per gait command (s)")
    ap.add_argument("--workers", type=int, default=40, help="evaluations for the 1- and 2-worker rates (0: skip)")
    ap.add_argument("--tiny", action="store_true", help="smoke test: 1 experiment, 2 seeds, 1 s walks, 2 pool evaluations")
    ap.add_argument("--out", type=Path, default=None, help=f"JSON output (default {RESULTS}; --tiny: none)")
    ap.add_argument("--scaling", type=int, default=0, metavar="ROUNDS",
                    help="only the 1- and 2-worker rates, ROUNDS alternations of --workers evaluations each (no JSON)")
    args = ap.parse_args()
    if args.scaling:
        return scaling(args)
    if args.tiny:
        args.experiments, args.seeds, args.seconds, args.workers = 1, 2, 1.0, 2
    out_path = args.out if args.out is not None else (None if args.tiny else RESULTS)
    settings = settings_of(args)
    scenarios = {k: scenario_for(s) for k, s in settings.items()}
    params = start_params()
    chain = STRATEGIES[args.strategy]
    report: dict = {
        "command": command_line("bench_world.py"),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "mujoco": mujoco.__version__,
                    "load_before": os.getloadavg()[0]},
        "settings": {k: {"spec": args.new if k == "new" else args.compare, **describe(s)} for k, s in settings.items()},
    }
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (other processes skew every speed figure)")
    for k, s in settings.items():
        print(f"{k:4s} = {report['settings'][k]['spec']}: {describe(s)}")

    speed = experiment_speed(scenarios, chain, params, range(args.experiments))
    for k, s in settings.items():
        speed[k]["raw_fixed_steps_per_s"] = raw_fixed_controls(s, 0.5 if args.tiny else 2.0)
    if args.workers:
        for k, sc in scenarios.items():
            payload = pickle.dumps((sc, chain, params))
            e1 = evaluations_per_second(payload, 1, args.workers)
            e2 = evaluations_per_second(payload, 2, args.workers)
            speed[k].update(evaluations_per_s_1_worker=e1, evaluations_per_s_2_workers=e2, speedup_2_workers=e2 / e1)
    report["speed"] = speed
    report["machine"]["load_after_speed"] = os.getloadavg()[0]
    labels = {
        "wall_per_experiment_s": ("wall per experiment (s)", "{:.3f}"),
        "cpu_per_experiment_s": ("CPU per experiment (s)", "{:.3f}"),
        "sim_per_experiment_s": ("experiment seconds (s)", "{:.2f}"),
        "physics_steps_per_experiment": ("physics steps per experiment", "{:.0f}"),
        "real_time_factor": ("real-time factor, wall (×)", "{:.1f}"),
        "real_time_factor_cpu": ("real-time factor, CPU (×)", "{:.1f}"),
        "steps_per_s": ("physics steps per CPU s", "{:.0f}"),
        "share_outside_mj_step": ("share of wall outside mj_step", "{:.1%}"),
        "throughput_vs_replay": ("throughput vs raw replay (CPU)", "{:.2f}"),
        "replay_steps_per_s": ("raw replay steps per CPU s", "{:.0f}"),
        "raw_fixed_steps_per_s": ("raw mj_step standing steps/s", "{:.0f}"),
        "evaluations_per_s_1_worker": ("evaluations/s, 1 worker", "{:.2f}"),
        "evaluations_per_s_2_workers": ("evaluations/s, 2 workers", "{:.2f}"),
        "speedup_2_workers": ("speedup 2 vs 1 workers (×)", "{:.2f}"),
    }
    print(f"\nspeed: {args.experiments} {args.strategy} experiments per setting, interleaved")
    print(f"{'':34s}" + "".join(f"{k:>12s}" for k in settings) + ("      new/old" if "old" in settings else ""))
    for key, (label, fmt) in labels.items():
        if key not in speed["new"]:
            continue
        vals = [speed[k][key] for k in settings]
        ratio = f"{vals[1] / vals[0]:13.2f}" if len(vals) == 2 and vals[0] else ""
        print(f"{label:34s}" + "".join(f"{fmt.format(v):>12s}" for v in vals) + ratio)

    if "old" in settings:
        seeds = range(args.first_seed, args.first_seed + args.seeds)
        figures = {k: behavior(sc, params, seeds, args.seconds) for k, sc in scenarios.items()}
        table = {key: check(figures["old"][key], figures["new"][key]) for key in figures["old"]}
        report["behavior"] = {"seeds": args.seeds, "first_seed": args.first_seed, "figures": table}
        print(f"\nbehavior check: {args.seeds} seeds from {args.first_seed}, pass when |new − old| ≤ max(5 %, 2·SE)")
        print(f"{'':26s}{'old':>9s}{'± σ':>8s}{'new':>9s}{'± σ':>8s}{'tol':>8s}")
        for key, r in table.items():
            print(f"{key:26s}{r['old']:9.3f}{r['old_std']:8.3f}{r['new']:9.3f}{r['new_std']:8.3f}{r['tolerance']:8.3f}  {'ok' if r['ok'] else 'FAIL'}")
        failed = [k for k, r in table.items() if not r["ok"]]
        report["behavior"]["passed"] = not failed
        print("behavior check: " + ("every figure within its tolerance" if not failed else f"{len(failed)} outside: {', '.join(failed)}"))
    if out_path is not None:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        out_path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"figures written to {out_path}")


if __name__ == "__main__":
    main()
