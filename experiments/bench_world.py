"""Speed of the MuJoCo soccer world: physics alone, the controller in the loop, and worker scaling.

    python experiments/bench_world.py [--experiments 40]

Prints, in one run:

1. raw ``mj_step`` steps/s of the scene with fixed controls (robot standing, constant targets);
2. raw ``mj_step`` steps/s replaying the recorded controls of a walking approach (the same
   contacts as 3, without any Python per tick: the physics cost of walking);
3. steps/s of full ``fast_approach`` rollouts (``AttackLeft.run``: walking engine, servo limits,
   behavior, checks in the loop), and the ratios 3/1 and 3/2;
4. the real-time factor on one core (simulated s per wall s of 3);
5. evaluations/s (one experiment each) with 1 and 2 worker processes, the scenario pickled to
   the workers, and the speedup.
"""

from __future__ import annotations

import argparse
import os
import pickle
import time
from concurrent.futures import ProcessPoolExecutor

import mujoco
import numpy as np

from pgrc_plugins.behaviors.soccer.approach import FastApproach
from pgrc_plugins.soccer.gait import default_gait
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.world import CONTROL_DT, SoccerWorld

STEPS_PER_TICK = 4


def raw_fixed_controls(seconds: float = 2.0) -> float:
    """mj_step steps/s with the robot standing on constant servo targets."""
    world = SoccerWorld()
    world.reset()
    m, d = world.model, world.data
    n = int(seconds / m.opt.timestep)
    t = time.perf_counter()
    mujoco.mj_step(m, d, nstep=n)
    return n / (time.perf_counter() - t)


def raw_replayed_walk(ticks: int = 1500) -> float:
    """mj_step steps/s replaying, open loop, the controls of a walking robot (no Python per tick)."""
    world = SoccerWorld()
    world.reset()
    world.walk(1.0, 0.0, 0.0)
    controls = []
    for _ in range(ticks):
        world.tick()
        controls.append(world.data.ctrl.copy())
    world.reset()
    m, d = world.model, world.data
    t = time.perf_counter()
    for ctrl in controls:
        d.ctrl[:] = ctrl
        mujoco.mj_step(m, d, nstep=STEPS_PER_TICK)
    return ticks * STEPS_PER_TICK / (time.perf_counter() - t)


def approach_rollouts(n: int) -> tuple[float, float]:
    """(steps/s, real-time factor) of n full fast_approach experiments, settle included."""
    scenario = AttackLeft()
    params = {"gait": default_gait()}
    scenario.run([FastApproach()], params, np.random.default_rng(0))  # build the world
    sim = 0.0
    t = time.perf_counter()
    for seed in range(n):
        trace = scenario.run([FastApproach()], params, np.random.default_rng(seed))
        sim += trace.sim_time + scenario.options.settle
    wall = time.perf_counter() - t
    return sim / (CONTROL_DT / STEPS_PER_TICK) / wall, sim / wall


_WORKER_SCENARIO: AttackLeft | None = None


def init_worker(payload: bytes) -> None:
    """Worker initializer: receive the pickled scenario once (its world is built on first use)."""
    global _WORKER_SCENARIO
    _WORKER_SCENARIO = pickle.loads(payload)


def one_experiment(seed: int) -> float:
    trace = _WORKER_SCENARIO.run([FastApproach()], {"gait": default_gait()}, np.random.default_rng(seed))
    return trace.sim_time


def evaluations_per_second(workers: int, n: int) -> float:
    """Experiments/s through a pool of ``workers`` processes (after one warm-up round)."""
    payload = pickle.dumps(AttackLeft())
    with ProcessPoolExecutor(max_workers=workers, initializer=init_worker, initargs=(payload,)) as pool:
        list(pool.map(one_experiment, range(workers * 4)))  # warm up: build the worlds
        t = time.perf_counter()
        list(pool.map(one_experiment, range(1000, 1000 + n), chunksize=2))
        return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--experiments", type=int, default=40, help="rollouts per measurement")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    fixed = raw_fixed_controls()
    replay = raw_replayed_walk()
    full, rtf = approach_rollouts(args.experiments)
    print(f"load average before the run             {load:9.2f}   (other processes skew every figure)")
    print(f"raw mj_step, fixed controls (standing)    {fixed:9.0f} steps/s")
    print(f"raw mj_step, replayed walking controls    {replay:9.0f} steps/s")
    print(f"full approach rollouts (controller in)    {full:9.0f} steps/s")
    print(f"ratio full / fixed controls               {full / fixed:9.2f}   (target ≥ 0.7)")
    print(f"ratio full / replayed walk (controller)   {full / replay:9.2f}")
    print(f"real-time factor, one core                {rtf:9.1f} ×   (target ≥ 60)")
    print(f"load average before the worker runs     {os.getloadavg()[0]:9.2f}   (2 workers need 2 idle cores)")
    e1 = evaluations_per_second(1, 4 * args.experiments)
    e2 = evaluations_per_second(2, 4 * args.experiments)
    print(f"evaluations/s, 1 worker                   {e1:9.2f}")
    print(f"evaluations/s, 2 workers                  {e2:9.2f}")
    print(f"speedup 2 vs 1 workers ({os.cpu_count()} cores)          {e2 / e1:9.2f} ×   (target ≥ 1.8)")


if __name__ == "__main__":
    main()
