"""The race that picks what a session returns (``selection.rule=race``).

A session's candidates (its incumbent, its optimizer's recommendation, its best centers) are
re-evaluated on the same fresh seeds, so that every experiment of one candidate has a twin, on
the same seed, for every other candidate. A challenger replaces the incumbent only when the race
shows, at one-sided confidence ``selection.confidence`` (Bonferroni over the challengers), that
it is better: its mean paired advantage minus t·s/√n must be positive, where s is the spread of
the paired differences pooled over the challengers and n the experiments per candidate. Among the
challengers that pass, the best mean wins. Without such evidence — also when the race is too
small to estimate the spread — the incumbent is kept: a noisy landscape then costs a session its
gain, never its start.

The incumbent is the session's start: what the layers below handed it, their gains included
(``selection.incumbent=start``). In a chain's last session, the hand-over has already compared that
start with the chain's start ⁰X on every term of the strategy; where it did not run, ⁰X is a
challenger. ``selection.incumbent=chain_start`` makes ⁰X the incumbent of a chain's last session
(before 2026-12-25 the only rule): a lower layer's gain then survives only with a kick shown better
than ⁰X on top of it.

``selection.race=confirm`` (the default) races in two stages: every candidate is *screened* on
``selection.screen`` paired evaluations, and only the leading challenger is then *confirmed* against
the incumbent on the rest of the race's evaluations, on seeds of its own (the screening chose the
leader on its seeds: they would flatter it). One test of one challenger needs no correction for
multiplicity, and the confirmation's experiments all go to the two points it compares, so a real
gain is confirmed more often for the same cost than by ``selection.race=all`` (every candidate on
every seed, tested together with a Bonferroni correction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pgrc.stats import t_quantile  # noqa: F401  (pgrc.learning.race.t_quantile: its home before pgrc.stats)


class FreshSeeds:
    """Points compared on the same fresh seeds — the hand-over's two starts, a race's candidates,
    the final re-evaluation's result, candidates and start: evaluation ``e`` of every point of a
    comparison runs on the seeds of ``e``, so that each has a twin on the same seed for every other
    point. The evaluations are laid out seed by seed (every point's ``e``-th, then every point's
    ``e+1``-th), so a world can reuse what one seed's experiments share (the soccer world's prefix
    cache). One ``FreshSeeds`` lays out the comparisons of one evaluator batch::

        fs = FreshSeeds()
        fs.add(key, [x0, x1], [6, 6])                  # 6 evaluations of each, on seeds 0..5
        results = evaluate([(x, e) for key, c, e, x in fs.items])
        fs.split(results)[key]                          # [[x0's 6 results], [x1's 6 results]]
    """

    def __init__(self) -> None:
        self.items: list[tuple[object, int, int, object]] = []  # (comparison, point index, evaluation, point)

    def add(self, key: object, points: list, evaluations: list[int], first: int = 0) -> None:
        """A comparison: point ``c`` gets ``evaluations[c]`` fresh evaluations (on the seeds of
        ``first``, ``first + 1``, ...: a second stage of a comparison starts past the first's seeds)."""
        for e in range(max(evaluations, default=0)):
            for c, x in enumerate(points):
                if e < evaluations[c]:
                    self.items.append((key, c, first + e, x))

    def split(self, results: list) -> dict[object, list[list]]:
        """The results of ``items`` (in order), per comparison and point."""
        out: dict[object, list[list]] = {}
        for (key, c, _, _), r in zip(self.items, results, strict=True):
            points = out.setdefault(key, [])
            while len(points) <= c:
                points.append([])
            points[c].append(r)
        return out


@dataclass
class Verdict:
    chosen: int  # index of the chosen candidate (0 = the incumbent)
    means: list[float]  # mean fitness per candidate
    advantages: list[float]  # mean paired advantage over the incumbent (0 for it)
    lower_bounds: list[float]  # advantage − t·s/√n (nan when the spread could not be estimated)
    tested: bool  # whether a spread was estimated (else: the best mean)


def decide(fitness: list[np.ndarray], confidence: float) -> Verdict:
    """``fitness[c][j]``: candidate c's experiment j, on the same seed j for every candidate;
    candidate 0 is the incumbent. ``confidence`` 0 keeps the best mean (no test); with too few
    experiments to estimate the spread (fewer than 2 degrees of freedom) the incumbent stays."""
    f = [np.asarray(x, float) for x in fitness]
    means = [float(x.mean()) for x in f]
    n = min(len(x) for x in f)
    diffs = [x[:n] - f[0][:n] for x in f[1:]]
    adv = [0.0] + [float(d.mean()) for d in diffs]
    df = len(diffs) * (n - 1)
    if not diffs:
        return Verdict(0, means, adv, [math.nan], False)
    if confidence <= 0:
        best = int(np.argmax(means))
        return Verdict(best, means, adv, [math.nan] * len(f), False)
    if df < 2:  # too few experiments to estimate a spread: no evidence, the incumbent stays
        return Verdict(0, means, adv, [math.nan] * len(f), False)
    ss = sum(float(((d - d.mean()) ** 2).sum()) for d in diffs)
    s = math.sqrt(ss / df)
    t = t_quantile(1 - (1 - confidence) / len(diffs), df)
    lower = [math.nan] + [a - t * s / math.sqrt(n) for a in adv[1:]]
    passing = [c for c in range(1, len(f)) if lower[c] > 0]
    chosen = max(passing, key=lambda c: adv[c]) if passing else 0
    return Verdict(chosen, means, adv, lower, True)
