"""Measure the paper's five strategies from a start point in the ``attack_left`` scenario.

For each strategy S1..S5 (conf/strategies/paper.yaml) over N seeds: the chain completion rate
without a fall, the mean f_WG, f_BC, f_BK and F = f_WG + f_BC + f_BK (paper eq. 2, unit weights as in
conf/fitness/paper.yaml), the kick's mean ball travel and progress toward the goal,
its mean angular error, the kick's peak ball speed, goals scored, and the striker: the share of
kicks whose ball was struck by the head (``kick_motion.HEAD_GEOMS``) and the most frequent striker
geom (``kick_motion.BallWatch``). The start is resolved as a run's would be (``pgrc.learning.start``):
``default`` = the groups' initial values (the hand-tuned ⁰X), ``reference`` = the best kick known,
or an earlier run's directory (``RUN_DIR``, ``RUN_DIR:S4``).

    python experiments/measure_strategies.py                        # ⁰X and the reference, 20 seeds
    python experiments/measure_strategies.py --start default --seeds 10 --first-seed 100
    python experiments/measure_strategies.py --start outputs/DATE/TIME:S4 --scenario attack_left_shifted
"""

from __future__ import annotations

import argparse
import collections
import math
import time

import numpy as np

from pgrc.params import ParameterSpace, split_groups
from pgrc.presets import strategy_behaviors
from pgrc.learning.start import StartConfig, resolve_start
from pgrc_plugins.fitness.soccer.approach import ApproachTerm
from pgrc_plugins.fitness.soccer.control import ControlTerm
from pgrc_plugins.fitness.soccer.kick import KickTerm
from pgrc_plugins.soccer.gait import GAIT_GROUP
from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.shifted import AttackLeftShifted

from pgrc.commands.bench import Study

STUDY = Study(
    doc="The paper's five strategies from a start point in the attack_left scenario",
    smoke=["--seeds", "1"], expect="S5", seeds="--seeds",
)

STRATEGIES = strategy_behaviors("soccer")  # conf/strategies/paper.yaml: S1..S5


SCENARIOS = {"attack_left": AttackLeft, "attack_left_shifted": AttackLeftShifted}


def default_params() -> dict[str, dict[str, float]]:
    return start_params("default")


def start_params(start: str) -> dict[str, dict[str, float]]:
    """{group: {param: raw value}} of a start (``default``, ``reference``, ``RUN_DIR[:S]``)."""
    space = ParameterSpace.from_groups([GAIT_GROUP, CONTROL_GROUP, KICK_GROUP])
    raw, _ = resolve_start(StartConfig(from_=start), space, AttackLeft().starts)
    return split_groups(dict(zip(space.names, raw.tolist())))


def measure(chain, params, seeds, scenario: AttackLeft) -> dict[str, float]:
    rows = []
    for seed in seeds:
        trace = scenario.run(chain, params, np.random.default_rng(seed))
        kick = trace.phase("kick")
        complete = all(p.outcome == "done" for p in trace.phases) and trace.status == "ok"
        k = kick.data if kick is not None and kick.outcome in ("done", "timeout") else {}
        rows.append(
            {
                "complete": complete,
                "f_WG": ApproachTerm().score(trace),
                "f_BC": ControlTerm().score(trace),
                "f_BK": KickTerm().score(trace),
                "travel": k.get("kick_travel", math.nan),
                "progress": k.get("kick_progress", math.nan),
                "angle": math.degrees(k.get("kick_angle_error", math.nan)),
                "peak": k.get("kick_peak_speed", math.nan),
                "goal": bool(k.get("goal", False)),
                "head": bool(k.get("head_strike", False)),
                "striker": k.get("striker", "") or "-",
                "sim": trace.sim_time,
                "outcomes": "/".join(p.outcome[0] for p in trace.phases),
            }
        )
    mean = lambda key: float(np.nanmean([r[key] for r in rows])) if any(not math.isnan(r[key]) for r in rows) else math.nan  # noqa: E731
    return {
        "complete": sum(r["complete"] for r in rows) / len(rows),
        "f_WG": mean("f_WG"),
        "f_BC": mean("f_BC"),
        "F": mean("f_WG") + mean("f_BC") + mean("f_BK"),
        "f_BK": mean("f_BK"),
        "travel": mean("travel"),
        "progress": mean("progress"),
        "angle": mean("angle"),
        "peak": mean("peak"),
        "goals": sum(r["goal"] for r in rows),
        "head": sum(r["head"] for r in rows) / len(rows),
        "striker": collections.Counter(r["striker"] for r in rows).most_common(1)[0][0],
        "sim": mean("sim"),
        "outcomes": " ".join(r["outcomes"] for r in rows),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--outcomes", action="store_true", help="print each seed's phase outcomes (d/t/f/s)")
    ap.add_argument("--goal-line", type=float, default=None, help="the scenario's goal_line option (m; default 0.8)")
    ap.add_argument("--start", action="append", default=None,
                    help="default | reference | RUN_DIR | RUN_DIR:S4 (repeatable; default: default and reference)")
    ap.add_argument("--scenario", default="attack_left", choices=sorted(SCENARIOS))
    args = ap.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    options = {} if args.goal_line is None else {"goal_line": args.goal_line}
    scenario = SCENARIOS[args.scenario](**options)
    for start in args.start or ["default", "reference"]:
        print(f"start {start}, {args.scenario}, goal line {scenario.options.goal_line} m")
        table(start_params(start), seeds, scenario, args)


def table(params, seeds, scenario, args) -> None:
    print(f"{'':4} {'complete':>8} {'f_WG':>6} {'f_BC':>6} {'f_BK':>6} {'F':>6} {'travel m':>8} {'toward m':>8} {'angle °':>7} {'peak m/s':>8} {'goals':>5} {'head':>5} {'striker':>10} {'sim s':>6}")
    wall = time.perf_counter()
    for name, chain in STRATEGIES.items():
        r = measure(chain, params, seeds, scenario)
        print(
            f"{name:4} {r['complete']:8.0%} {r['f_WG']:6.3f} {r['f_BC']:6.3f} {r['f_BK']:6.3f} {r['F']:6.3f} {r['travel']:8.2f} {r['progress']:8.2f} "
            f"{r['angle']:7.1f} {r['peak']:8.2f} {r['goals']:>2}/{args.seeds:<2} {r['head']:5.0%} {r['striker']:>10} {r['sim']:6.2f}"
        )
        if args.outcomes:
            print(f"     {r['outcomes']}")
    print(f"({args.seeds} seeds from {args.first_seed}; {time.perf_counter() - wall:.1f} s wall)")


if __name__ == "__main__":
    main()
