"""Walking with the default gait parameters, over seeds: speeds, turn rate, falls, B1/B2 times.

    python experiments/measure_gait.py [--seeds 10] [--seconds 4]

Each seed draws the scenario noise of ``attack_left`` (friction scale, servo bias and per-tick
noise, start jitter). The robot walks ``--seconds`` with each command; speeds are measured after
a 0.5 s start-up; then B1 (fast_approach) and B2 (aligning_approach) run the task (ball 0.5 m
ahead) and their time to reach the ready position is reported.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from pgrc_plugins.behaviors.soccer.approach import AligningApproach, FastApproach
from pgrc_plugins.fitness.soccer.approach import ApproachTerm
from pgrc_plugins.soccer.gait import default_gait
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.world import CONTROL_DT

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
from _common import walk  # noqa: E402

STUDY = Study(
    doc="Walking with the default gait parameters, over seeds: speeds, turn rate, falls, B1/B2 times",
    smoke=["--seeds", "1", "--seconds", "1"], expect="fast_approach", seeds="--seeds",
)

COMMANDS = {"forward": (1, 0, 0), "sideways (left)": (0, 1, 0), "backward": (-1, 0, 0), "turn (ccw)": (0, 0, 1)}
def approach(scenario: AttackLeft, behavior, seed: int) -> tuple[str, float, float]:
    trace = scenario.run([behavior()], {"gait": default_gait()}, np.random.default_rng(seed))
    p = trace.phases[0]
    return p.outcome, p.end_time - p.start_time, ApproachTerm().score(trace)


def fmt(values) -> str:
    v = np.array([x for x in values if not math.isnan(x)])
    return f"{v.mean():7.3f} ± {v.std():5.3f}  [{v.min():6.3f}, {v.max():6.3f}]" if len(v) else "   n/a"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    scenario = AttackLeft()
    seeds = range(args.seeds)
    print(f"default gait, {args.seeds} seeds, {args.seconds:.1f} s per command (mean ± std [min, max])")
    falls = 0
    for label, cmd in COMMANDS.items():
        rows = [walk(scenario, default_gait(), cmd, int(args.seconds / CONTROL_DT), s) for s in seeds]
        falls += sum(r[3] for r in rows)
        unit, col = ("rad/s", 2) if label.startswith("turn") else ("m/s", 0 if cmd[0] else 1)
        print(f"  {label:16s} {fmt(r[col] for r in rows)} {unit}   falls {sum(r[3] for r in rows)}")
    for behavior in (FastApproach, AligningApproach):
        rows = [approach(scenario, behavior, s) for s in seeds]
        done = sum(r[0] == "done" for r in rows)
        times = [r[1] for r in rows if r[0] == "done"]
        print(
            f"  {behavior.name:18s} reached {done}/{len(rows)}  time {fmt(times)} s   "
            f"f_WG {fmt(r[2] for r in rows)}   outcomes {sorted({r[0] for r in rows})}"
        )
    print(f"  falls in walking trials: {falls}")


if __name__ == "__main__":
    main()
