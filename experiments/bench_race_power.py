"""The end-of-session race's power for its cost: one stage (every candidate on every seed, one
Bonferroni test) against two (screen every candidate, confirm the leader alone on seeds of its own).

    python experiments/bench_race_power.py                  # 1000 draws per cell (seconds)
    python experiments/bench_race_power.py --draws 200      # a quick look

Both races use ``pgrc.learning.race.decide`` exactly as a session does (``selection.race=all`` and
``selection.race=confirm``, ``selection.screen=3``, confidence 0.95) on the same draws: 5 candidates
(the incumbent and 4 challengers, as a layer-3 race of PG has), each experiment's fitness the
candidate's mean plus a seed effect shared by every candidate on that seed (sd 0.5) and its own noise
(sd 1: the gains below are in units of one experiment's own noise). One challenger is better by
``gain``, the others are not; the race has ``R`` evaluations of one experiment. Printed per (R,
gain): the share of draws whose race returns the better challenger (power; at gain 0: the share that
returns any challenger, the false-alarm rate), for each race.

A third column asks whether the confirmation should stop as soon as it is decided (a sequential
test, as racing methods do), giving what it saves back to learning: the confirmation split into
``--looks`` looks, each tested by ``decide`` at confidence 1 − 0.05/looks (Bonferroni over the
looks, so the false-alarm rate stays ≤ 5 %), stopped when the challenger passes, when its upper
bound falls below 0, or at an earlier look when its mean advantage is ≤ 0 (futility). Printed: its
power and the share of the confirmation's evaluations it spent.
"""

from __future__ import annotations

import argparse

import numpy as np

from pgrc.commands.bench import Study
from pgrc.learning.race import decide

STUDY = Study(
    doc="The race's power for its cost: one stage against screen-then-confirm (selection.race)",
    smoke=["--draws", "20"], expect="confirm",
)

CANDIDATES = 5
SCREEN = 3


def sequential(incumbent: np.ndarray, challenger: np.ndarray, looks: int) -> tuple[int, int]:
    """The confirmation stopped as soon as it is decided: (1 if the challenger won else 0, the
    experiments of each of the two it spent)."""
    n = len(incumbent)
    cuts = sorted({max(3, round(n * (i + 1) / looks)) for i in range(looks)})
    for i, c in enumerate(cuts):
        v = decide([incumbent[:c], challenger[:c]], 1 - 0.05 / looks)
        if v.chosen == 1:
            return 1, c
        adv = v.advantages[1]
        if adv + (adv - v.lower_bounds[1]) < 0 or (adv <= 0 and i < len(cuts) - 1):
            return 0, c
    return 0, cuts[-1]


def races(rng: np.random.Generator, gain: float, budget: int, looks: int = 2) -> tuple[bool, bool, bool, float]:
    """(all, confirm, sequential confirm, the share of the confirmation the sequential one spent):
    whether each race returned the challenger that is better (gain > 0) or any challenger (gain 0),
    on the same draw."""
    per = budget // CANDIDATES
    confirm_n = (budget - CANDIDATES * SCREEN) // 2
    n = max(per, SCREEN + confirm_n)
    means = np.zeros(CANDIDATES)
    means[-1] = gain
    shared = rng.normal(0, 0.5, n)
    draws = [m + shared + rng.normal(0, 1.0, n) for m in means]
    one = decide([d[:per] for d in draws], 0.95).chosen
    leader = 1 + int(np.argmax([d[:SCREEN].mean() for d in draws[1:]]))
    two = decide([draws[0][SCREEN:SCREEN + confirm_n], draws[leader][SCREEN:SCREEN + confirm_n]], 0.95).chosen
    won, spent = sequential(draws[0][SCREEN:SCREEN + confirm_n], draws[leader][SCREEN:SCREEN + confirm_n], looks)
    two, seq = (leader if two else 0), (leader if won else 0)
    hit = (lambda c: c == CANDIDATES - 1) if gain > 0 else (lambda c: c != 0)
    return hit(one), hit(two), hit(seq), spent / confirm_n


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--looks", type=int, default=2, help="looks of the sequential confirmation")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(f"{CANDIDATES} candidates, one better by `gain` (in sd of one experiment), {args.draws} draws per cell")
    print(f"{'evaluations':>11} {'gain':>5} {'all: returns it':>16} {'confirm: returns it':>20} "
          f"{f'sequential ({args.looks} looks): returns it, spends':>40}")
    for budget in (30, 45, 60, 90):
        for gain in (0.0, 0.25, 0.5, 0.75, 1.0):
            hits = np.array([races(rng, gain, budget, args.looks) for _ in range(args.draws)])
            a, c, q, spent = hits.mean(axis=0)
            print(f"{budget:11d} {gain:5.2f} {a:16.1%} {c:20.1%} {q:29.1%} {spent:10.0%}")
    print("(gain 0: the share of draws that returned a challenger no better than the incumbent)")


if __name__ == "__main__":
    main()
