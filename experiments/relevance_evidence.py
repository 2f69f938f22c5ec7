"""How much evidence of an effect PG's own policies carry, iteration by iteration: why no
relevance rule can freeze the no-effect parameters early without freezing effective ones.

    python experiments/relevance_evidence.py                     # the 11 landscapes with no-effect parameters
    python experiments/relevance_evidence.py --landscapes chain25-far --holdout --seeds 20

For each landscape and seed it runs plain PG at the protocol of ``bench_landscapes.py`` (240
evaluations of 2 experiments, p = 17 policies, ε = 0.1, η = 3) and, after each iteration,
regresses the policies' fitnesses on their perturbation signs (``pgrc.optimizers.relevance.pooled_evidence``,
the regression of pgrc's rule) over two windows: the last 3 iterations (pgrc's default) and every
iteration so far (the most a rule can pool). For each kind of parameter (no-effect, weak, strong)
it prints, per iteration, the median |t| of the pooled slope (|b_j|/se_j) and the share of
parameters with |t| < 1, i.e. whose slope is within one standard error of zero, as a no-effect
parameter's is 68 % of the time. A rule that tells "no effect" apart early needs the weak and
strong parameters' |t| well above 1 early; the rule's decision only chooses where on that
trade-off it sits (docs/learning.md, finding 8).
"""

from __future__ import annotations

import argparse

import numpy as np

from pgrc.optimizers import relevance
from pgrc.commands.bench import Study, shared
from pgrc.optimizers import PG

shared(__file__, "_common", "landscapes")  # experiments/_common.py and landscapes.py, importable by name
from _common import BUDGET_FACTOR, EPS, ETA, EXPERIMENTS, LAMBDA  # noqa: E402
from landscapes import SPECS, make  # noqa: E402


STUDY = Study(
    doc="How much evidence of an effect PG's own policies carry, iteration by iteration, on the landscapes",
    smoke=["--seeds", "1", "--landscapes", "chain25-far"], expect="strong: median abs t", seeds="--seeds",
)

KINDS = ("no_effect", "weak", "strong")


def session(L, seed: int) -> list[dict]:
    """One PG session; per iteration, |t| of every parameter over the two windows."""
    rng, noise = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])
    opt = PG(L.x0, np.full(L.k, EPS), np.ones(L.k, bool), rng, eta=ETA, policies_factor=LAMBDA)
    used, history, out = 1, [], []
    while used + opt.batch_size() + 1 <= BUDGET_FACTOR * L.k:
        pts = np.asarray(opt.ask())
        signs = opt._pending.copy()  # the policies' perturbation signs (what PG.tell regresses on)
        f = L.evaluate(pts, noise, EXPERIMENTS)
        opt.tell(pts, f)
        used += len(pts) + 1  # the center is evaluated and counted, as in the bench
        history.append((signs, f))
        row = {}
        for label, hist in (("last 3", history[-3:]), ("all", history)):
            ev = relevance.pooled_evidence([s for s, _ in hist], [v for _, v in hist])
            row[label] = None if ev is None else np.abs(ev.t_lin)
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--landscapes", nargs="*", default=None, help="names (default: those with no-effect parameters)")
    ap.add_argument("--holdout", action="store_true", help="the held-out draws (NAME/holdout)")
    args = ap.parse_args(argv)
    names = args.landscapes or [n for n in SPECS if SPECS[n][1] > 0]
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        ap.error(f"unknown landscape(s) {unknown}; valid: {', '.join(SPECS)}")
    for window in ("last 3", "all"):
        print(f"\n## window: {window} iterations\n")
        print("| iteration | " + " | ".join(f"{k}: median abs t, share < 1" for k in KINDS) + " |")
        print("|---|" + "---|" * len(KINDS))
        per_it: dict[int, dict[str, list[np.ndarray]]] = {}
        for n in names:
            L = make(f"{n}/holdout", *SPECS[n]) if args.holdout else make(n, *SPECS[n])
            for seed in range(args.seeds):
                for i, row in enumerate(session(L, seed), start=1):
                    if row[window] is None:
                        continue
                    d = per_it.setdefault(i, {k: [] for k in KINDS})
                    for k in KINDS:
                        d[k].append(row[window][getattr(L, k)])
        for i in sorted(per_it):
            cells = []
            for k in KINDS:
                t = np.concatenate(per_it[i][k]) if per_it[i][k] else np.array([])
                t = t[np.isfinite(t)]
                cells.append("–" if t.size == 0 else f"{np.median(t):.2f}, {100 * np.mean(t < 1):.0f} %")
            print(f"| {i} | " + " | ".join(cells) + " |")
    print(f"\n{len(names)} landscapes × {args.seeds} seeds{' (held out)' if args.holdout else ''}: {', '.join(names)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
