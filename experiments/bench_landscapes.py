"""PG, PG-RC (the paper's rule and pgrc's), an oracle PG, CMA-ES and random search on the
landscapes of ``experiments/landscapes.py``, at the paper's budget and protocol.

    python experiments/bench_landscapes.py                      # 20 seeds, every landscape and row
    python experiments/bench_landscapes.py --seeds 2 --landscapes sep50-far --rows pg pgrc   # smoke
    python experiments/bench_landscapes.py --write docs         # also docs/learning.md's tables + figures

Protocol (per landscape and seed): a budget of 10·k evaluations (k = 24: 240), each evaluation the
mean of 2 experiments; the start is evaluated first (counted); PG-type rows use p = max(2,
round(0.7·|J|)) policies, ε = 0.1, η = 3 and evaluate (and count) their center after every step,
and start an iteration only if its p + 1 evaluations fit in what is left. CMA-ES (pycma, in the
normalized box with bounds [0, 1], default popsize) evaluates and counts its mean after every
generation, the same way (``pgrc.optimizers.cmaes.CMAES``). Random search (``pgrc.optimizers.random_search.RandomSearch``)
samples the box uniformly, 10 points a batch, and returns its best noisy point. The result of a row is its recommendation at the end — PG: the mean of its last 3 centers; CMA-ES: its
mean — scored noise-free, as a fraction of the optimum (1).

Rows: ``pg``; ``pgrc-paper`` (T_r = 0.03 on the unit gradient, λ = 0.8, the fixed step);
``pgrc`` (pgrc's evidence rule and adaptive step, the defaults); ``oracle`` (PG on the effective parameters only, from the start:
what relevance can buy at most); ``cma-0.05`` … ``cma-0.3`` (σ0 sweep); ``random``. Extra rows
for ablations of pgrc's rule: ``pgrc-noprobe`` (frozen parameters not perturbed, hence never
re-admitted), ``pgrc-paperstep`` (the paper's step length, not kept per parameter),
``pgrc-activep`` (p from the active parameters, the paper's, instead of from all),
``pgrc-chi2`` (freeze on the absolute χ² level of the evidence instead of the relative rule),
``pgrc-z1`` (the relative decision's bounds at ±1 se, the default before 2026-12-16), ``pgrc-z1.5``,
``pgrc-w6`` (6 iterations pooled), ``pgrc-k0.5`` (κ = 0.5), ``pgrc-w16`` and ``pgrc-w16-k0.5``
(the whole session pooled, κ = 0.3 and 0.5), ``pgrc-session`` (the whole session pooled and an
absolute test, |t| < 1 freezes: ``SessionEvidence``, a design study, not a pgrc option), ``pgrc-last`` and ``pg-last`` (the last
center returned instead of the mean of the last 3), ``oracle-step`` (the oracle with pgrc's
per-parameter step length), ``pg-adaptive`` (PG with pgrc's adaptive step,
``algorithm.step_rule=adaptive``) and ``pgrc-fixed`` (pgrc's rule with PG's fixed step),
``pgrc-exact`` and ``pgrc-exact-fixed`` (the no-effect parameters excluded from the start, as
pgrc's learner excludes parameters no experiment reads: ``pgrc.learning.exact``; a landscape's no-effect
parameters are never read). ``--holdout`` draws every landscape afresh from the same construction
(NAME/holdout): an out-of-sample check of choices made on the default draws.

Columns: final fitness (median [IQR]); seeds reaching 90 % of the optimum and the median
evaluations to get there (over all seeds, unreached = ∞); the median evaluations to reach PG's
median final fitness (same convention); the shares of no-effect, weak and strong parameters
frozen at the end; the paired Wilcoxon signed-rank test of the final fitness against PG
(p-value, and the median paired difference).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from pgrc.commands.bench import Study, shared
from pgrc.optimizers.cmaes import CMAES
from pgrc.optimizers import PG
from pgrc.optimizers.pg_rc import PGRC
from pgrc.optimizers.random_search import RandomSearch
from pgrc.stats import wilcoxon

shared(__file__, "_common", "landscapes")  # experiments/_common.py and landscapes.py, importable by name
from _common import BUDGET_FACTOR, EPS, ETA, EXPERIMENTS, LAMBDA  # noqa: E402
from landscapes import SPECS, Landscape, landscapes, make  # noqa: E402


STUDY = Study(
    doc="PG, PG-RC, an oracle PG, CMA-ES and random search on the 24-D landscapes, at the paper's budget",
    smoke=["--seeds", "1", "--landscapes", "sep50-far", "--rows", "pg", "pgrc"], expect="sep50-far",
    seeds="--seeds", out="--write",
)

SIGMAS = (0.05, 0.1, 0.2, 0.3)
ROWS = ["pg", "pgrc-paper", "pgrc", "oracle"] + [f"cma-{s:g}" for s in SIGMAS] + ["random"]
# pgrc's rule and its ablations: PGRC keyword arguments on top of the evidence rule's defaults
PGRC_ROWS = {
    "pgrc": {},
    "pgrc-noprobe": {"relevance_probe": False},
    "pgrc-paperstep": {"relevance_step": "paper"},
    "pgrc-activep": {"relevance_policies": "active"},
    "pgrc-chi2": {"relevance_decision": "chi2", "evidence_threshold": 0.5, "evidence_keep": 4.6},
    "pgrc-z1": {"relevance_confidence": 1.0},  # the relative decision's bounds at ±1 se (the default until 2026-12-16)
    "pgrc-last": {"average": 1},  # returns its last center instead of the mean of its last 3
    "pgrc-z1.5": {"relevance_confidence": 1.5},  # bounds at ±1.5 se
    "pgrc-w6": {"relevance_window": 6},  # 6 iterations pooled instead of 3
    "pgrc-k0.5": {"relevance_ratio": 0.5},  # freeze below half the largest vouched-for slope
    "pgrc-w16": {"relevance_window": 16},  # the whole session pooled (13 iterations at this budget)
    "pgrc-w16-k0.5": {"relevance_window": 16, "relevance_ratio": 0.5},
    "pgrc-fixed": {"step_rule": "fixed"},  # PG's fixed step η·ε (pgrc's default before the adaptive step)
}
#: rows whose no-effect parameters are excluded from the start, as pgrc's learner excludes what no
#: experiment reads (pgrc.learning.exact; a landscape's no-effect parameters are never read)
EXACT_ROWS = {"pgrc-exact": {}, "pgrc-exact-fixed": {"step_rule": "fixed"}}
EXTRA_ROWS = [r for r in PGRC_ROWS if r != "pgrc"] + ["pgrc-session", "oracle-step", "pg-last", "pg-adaptive",
                                                      *EXACT_ROWS]
GRID = np.arange(1, BUDGET_FACTOR * 24 + 1)  # evaluations used (the start is the first)
BEGIN, END = "<!-- bench_landscapes: begin -->", "<!-- bench_landscapes: end -->"
BEGIN_HOLDOUT, END_HOLDOUT = "<!-- bench_landscapes holdout: begin -->", "<!-- bench_landscapes holdout: end -->"


class SessionEvidence(PGRC):
    """A design study, not a pgrc option: the evidence of the whole session (up to 16 iterations,
    the regression of ``pgrc.optimizers.relevance.pooled_evidence``) and an *absolute* decision, the usual
    test for "no effect": from the 4th iteration on, freeze an active parameter whose pooled slope
    is within one standard error of zero, |t_lin| < 1, and shows no optimum, |t_curv| < 2;
    re-admit a frozen one (its probes go on) when |t_lin| ≥ 3 or |t_curv| ≥ 3. With no effect,
    |t_lin| < 1 in 68 % of the iterations, so nearly every no-effect parameter freezes at some
    point and stays frozen; the row measures what the freezes of the effective ones cost."""

    WINDOW, START, FREEZE, CURVATURE, READMIT = 16, 4, 1.0, 2.0, 3.0
    MAX_WINDOW = WINDOW

    def _update_evidence(self, signs: np.ndarray, f: np.ndarray):
        from pgrc.optimizers import relevance

        self.readmitted = []
        self._history.append((signs.copy(), f.copy()))
        del self._history[:-self.WINDOW]
        ev = relevance.pooled_evidence([s for s, _ in self._history], [v for _, v in self._history])
        if ev is None:
            return np.full(self.x.size, np.nan), []
        if len(self._history) < self.START:
            return ev.level, []
        t_lin, t_curv = np.abs(ev.t_lin), np.abs(np.nan_to_num(ev.t_curv, nan=0.0))
        known = np.isfinite(t_lin)
        freeze = self.active & known & (t_lin < self.FREEZE) & (t_curv < self.CURVATURE)
        readmit = self.learn & ~self.active & known & ((t_lin >= self.READMIT) | (t_curv >= self.READMIT))
        if not (self.active & ~freeze).any():
            freeze[:] = False  # keep something to learn
        self.active = (self.active & ~freeze) | readmit
        self.readmitted = [int(j) for j in np.flatnonzero(readmit)]
        return ev.level, [int(j) for j in np.flatnonzero(freeze)]


def _pg_like(row: str, L: Landscape, rng: np.random.Generator):
    eps = np.full(L.k, EPS)
    learn = np.ones(L.k, bool)
    if row == "pg":
        return PG(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA)
    if row == "pg-last":  # PG returning its last center (the paper's), not the mean of its last 3
        return PG(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA, average=1)
    if row == "pg-adaptive":  # PG with the adaptive step
        return PG(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA, step_rule="adaptive")
    if row in EXACT_ROWS:
        opt = PGRC(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA, relevance_rule="evidence",
                   **EXACT_ROWS[row])
        opt.exclude([int(j) for j in np.flatnonzero(L.no_effect)])
        return opt
    if row == "oracle":
        return PG(L.x0, eps, ~L.no_effect, rng, eta=ETA, policies_factor=LAMBDA)
    if row == "pgrc-paper":
        return PGRC(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA, relevance_rule="paper",
                    relevance_threshold=0.03, forgetting=0.8, relevance_warmup=0, step_rule="fixed")
    if row == "oracle-step":  # the oracle with pgrc's per-parameter step length
        return PG(L.x0, eps, ~L.no_effect, rng, eta=ETA * math.sqrt((~L.no_effect).sum() / L.k),
                  policies_factor=LAMBDA)
    if row == "pgrc-session":
        return SessionEvidence(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA, relevance_rule="evidence")
    kw = PGRC_ROWS.get(row, VARIANTS.get(row))
    if kw is None:
        raise KeyError(row)
    return PGRC(L.x0, eps, learn, rng, eta=ETA, policies_factor=LAMBDA, relevance_rule="evidence", **kw)


VARIANTS: dict[str, dict] = {}  # ad-hoc rows (name → PGRC keywords), for design studies


def run_one(row: str, L: Landscape, seed: int) -> dict:
    """One session; returns the noise-free learning curve (evaluations used → recommendation's
    fitness), the final fitness and the frozen mask."""
    budget = BUDGET_FACTOR * L.k
    rng = np.random.default_rng([seed, 1])  # the optimizer's draws
    noise = np.random.default_rng([seed, 2])  # the experiments' noise
    used = 1
    L.evaluate(L.x0[None], noise, EXPERIMENTS)  # the start, counted
    curve = [(used, float(L.true(L.x0)[0]))]
    frozen = np.zeros(L.k, bool)
    eps, learn = np.full(L.k, EPS), np.ones(L.k, bool)
    if row.startswith("cma-"):  # pgrc's CMA-ES (pycma): normalized box, bounds [0, 1], default popsize
        opt = CMAES(L.x0, eps, learn, rng, sigma0=float(row[4:]))  # evaluates (and counts) its mean
    elif row == "random":  # uniform in the box; its center is its best noisy point
        opt = RandomSearch(L.x0, eps, learn, rng, batch=10, radius=1.0)
    else:
        opt = _pg_like(row, L, rng)
    # the learner's loop: ask, evaluate, tell, evaluate the center if the optimizer wants it, while it fits
    while not opt.stop_reason and opt.batch_size() > 0 and \
            used + opt.batch_size() + int(opt.evaluates_center) <= budget:
        pts = np.asarray(opt.ask())
        opt.tell(pts, L.evaluate(pts, noise, EXPERIMENTS))
        used += len(pts)
        if opt.evaluates_center:  # counted, and told, as the learner does
            center = np.array(opt.center, float)
            opt.tell([center], L.evaluate(center[None], noise, EXPERIMENTS), kind="center")
            used += 1
        curve.append((used, float(L.true(opt.recommendation())[0])))
    final = curve[-1][1]
    if isinstance(opt, PGRC):
        frozen = ~opt.active
    return {"curve": curve, "final": final, "frozen": frozen}


def on_grid(curve: list[tuple[int, float]], grid: np.ndarray) -> np.ndarray:
    """The recommendation's fitness after each number of evaluations (step function)."""
    used = np.array([u for u, _ in curve])
    f = np.array([v for _, v in curve])
    return f[np.searchsorted(used, grid, side="right") - 1]


def first_reach(curve, target: float) -> float:
    for u, f in curve:
        if f >= target:
            return float(u)
    return math.inf


def median_inf(v: list[float]) -> float:
    return float(np.median(np.asarray(v, float)))  # ∞ sorts last: the median is ∞ when half miss


def study(L: Landscape, rows: list[str], seeds: list[int]) -> dict:
    runs = {r: [run_one(r, L, s) for s in seeds] for r in rows}
    out = {}
    pg_final = np.array([x["final"] for x in runs["pg"]]) if "pg" in runs else None
    pg_target = float(np.median(pg_final)) if pg_final is not None else math.nan
    for r, rs in runs.items():
        finals = np.array([x["final"] for x in rs])
        frozen = np.array([x["frozen"] for x in rs])
        reach90 = [first_reach(x["curve"], 0.9) for x in rs]
        reach_pg = [first_reach(x["curve"], pg_target) for x in rs]
        row = {
            "final": finals,
            "median": float(np.median(finals)),
            "q1": float(np.percentile(finals, 25)),
            "q3": float(np.percentile(finals, 75)),
            "n90": int(np.isfinite(reach90).sum()),
            "e90": median_inf(reach90),
            "e_pg": median_inf(reach_pg),
            "frozen_none": _share(frozen, L.no_effect),
            "frozen_weak": _share(frozen, L.weak),
            "frozen_strong": _share(frozen, L.strong),
            "curve": np.median(np.array([on_grid(x["curve"], GRID) for x in rs]), axis=0),
        }
        if pg_final is not None and r != "pg":
            d = finals - pg_final
            row["p"] = wilcoxon(d)
            row["dmed"] = float(np.median(d))
        out[r] = row
    return {"rows": out, "pg_target": pg_target}


def _share(frozen: np.ndarray, mask: np.ndarray) -> float:
    return float(frozen[:, mask].mean()) if mask.any() else math.nan


def _e(v: float) -> str:
    return "∞" if math.isinf(v) else f"{v:.0f}"


def _pct(v: float) -> str:
    return "–" if math.isnan(v) else f"{100 * v:.0f} %"


def table(name: str, L: Landscape, res: dict, seeds: int) -> list[str]:
    lines = [f"**{name}** ({L.shape}, {L.no_effect.sum()} no-effect / {L.weak.sum()} weak / "
             f"{L.strong.sum()} strong, start {L.start}, noise {L.noise}; f(x0) = {L.true(L.x0)[0]:.3f}; "
             f"PG's median final {res['pg_target']:.3f})", "",
             "| row | final (median [IQR]) | 90 %: seeds, median evals | evals to PG's final | "
             "frozen: no-effect / weak / strong | vs PG: Δ median, Wilcoxon p |",
             "|---|---|---|---|---|---|"]
    for r, x in res["rows"].items():
        vs = "–" if "p" not in x else f"{x['dmed']:+.3f}, p = {x['p']:.3g}"
        lines.append(f"| {r} | {x['median']:.3f} [{x['q1']:.3f}, {x['q3']:.3f}] | {x['n90']}/{seeds}, "
                     f"{_e(x['e90'])} | {_e(x['e_pg'])} | {_pct(x['frozen_none'])} / {_pct(x['frozen_weak'])} / "
                     f"{_pct(x['frozen_strong'])} | {vs} |")
    return lines


def targets(all_res: dict, Ls: dict, seeds: int) -> list[str]:
    """The issue's targets, landscape by landscape."""
    lines = ["| landscape | oracle − PG (p) | clear? | gain captured: final / evals | no-effect frozen | "
             "strong frozen | pgrc vs PG (Δ, p) | best CMA σ0 (median) | pgrc vs best CMA (Δ, p) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, res in all_res.items():
        R = res["rows"]
        if not {"pg", "pgrc", "oracle"} <= set(R):
            continue
        pg, rc, orc = R["pg"], R["pgrc"], R["oracle"]
        gain = orc["median"] - pg["median"]
        clear = orc["p"] < 0.01 and gain >= 0.02
        cap_f = (rc["median"] - pg["median"]) / gain if gain > 0 else math.nan
        e_pg_pg, e_pg_or, e_pg_rc = pg["e_pg"], orc["e_pg"], rc["e_pg"]
        cap_e = ((e_pg_pg - e_pg_rc) / (e_pg_pg - e_pg_or)
                 if all(map(math.isfinite, (e_pg_pg, e_pg_or, e_pg_rc))) and e_pg_pg > e_pg_or else math.nan)
        cmas = [r for r in R if r.startswith("cma-")]
        best = max(cmas, key=lambda r: R[r]["median"]) if cmas else None
        if best:
            d = rc["final"] - R[best]["final"]
            vs_cma = f"{np.median(d):+.3f}, p = {wilcoxon(d):.2g}"
            best_s = f"{best[4:]} ({R[best]['median']:.3f})"
        else:
            vs_cma = best_s = "–"
        lines.append(
            f"| {name} | {gain:+.3f} (p = {orc['p']:.2g}) | {'yes' if clear else 'no'} | "
            f"{_pct(cap_f) if clear else '–'} / {_pct(cap_e) if clear else '–'} | {_pct(rc['frozen_none'])} | "
            f"{_pct(rc['frozen_strong'])} | {rc['dmed']:+.3f}, p = {rc['p']:.2g} | {best_s} | {vs_cma} |")
    return lines


def frontier(all_res: dict, Ls: dict) -> list[str]:
    """Every relevance rule's freezing against what it costs, over the landscapes that have
    no-effect parameters: the issue's pair of targets (≥ 80 % of the no-effect, ≤ 5 % of the
    strong frozen) beside the rule's losses and wins against PG (paired Wilcoxon, p < 0.05)."""
    rows = [r for r in ["pgrc-paper", "pgrc"] + [r for r in EXTRA_ROWS if r.startswith("pgrc-")]
            if any(r in res["rows"] for res in all_res.values())]
    names = [n for n in all_res if Ls[n].no_effect.any()]
    lines = ["| rule | no-effect frozen (median [range]) | weak frozen | strong frozen | "
             "worse than PG (p < 0.05) | better | median Δ vs PG [range] | both freezing targets |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        got = [all_res[n]["rows"][r] for n in names if r in all_res[n]["rows"]]
        if not got:
            continue
        none = np.array([x["frozen_none"] for x in got])
        weak = np.array([x["frozen_weak"] for x in got if not math.isnan(x["frozen_weak"])])
        strong = np.array([x["frozen_strong"] for x in got])
        d = np.array([x["dmed"] for x in got])
        worse = sum(x["p"] < 0.05 and x["dmed"] < 0 for x in got)
        better = sum(x["p"] < 0.05 and x["dmed"] > 0 for x in got)
        met = sum(x["frozen_none"] >= 0.8 and x["frozen_strong"] <= 0.05 for x in got)
        span = lambda v: f"{_pct(float(np.median(v)))} [{_pct(float(v.min()))}, {_pct(float(v.max()))}]"
        lines.append(f"| {r} | {span(none)} | {span(weak) if weak.size else '–'} | {span(strong)} | "
                     f"{worse}/{len(got)} | {better}/{len(got)} | {np.median(d):+.3f} [{d.min():+.3f}, {d.max():+.3f}] | "
                     f"{met}/{len(got)} |")
    return lines


def sweep(all_res: dict) -> list[str]:
    """Median final fitness per landscape of PG, pgrc's PG-RC, the oracle and every CMA-ES σ0."""
    rows = [r for r in ["pg", "pgrc", "oracle", "oracle-step"] + [f"cma-{s:g}" for s in SIGMAS] + ["random"]
            if any(r in res["rows"] for res in all_res.values())]
    lines = ["| landscape | " + " | ".join(rows) + " |", "|---|" + "---|" * len(rows)]
    for name, res in all_res.items():
        R = res["rows"]
        cmas = [r for r in R if r.startswith("cma-")]
        best = max(cmas, key=lambda r: R[r]["median"]) if cmas else None
        cells = [("–" if r not in R else (f"**{R[r]['median']:.3f}**" if r == best else f"{R[r]['median']:.3f}"))
                 for r in rows]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def figures(all_res: dict, Ls: dict, out: Path, suffix: str = "") -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(all_res)
    cols = 4
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False, sharex=True)
    style = {"pg": ("k", "-"), "pgrc-paper": ("tab:red", ":"), "pgrc": ("tab:blue", "-"),
             "oracle": ("tab:green", "--"), "random": ("0.6", "-"), "oracle-step": ("tab:olive", "-.")}
    for ax, name in zip(axes.flat, names):
        R = all_res[name]["rows"]
        cmas = [r for r in R if r.startswith("cma-")]
        best = max(cmas, key=lambda r: R[r]["median"]) if cmas else None
        for r, x in R.items():
            if (r.startswith("cma-") and r != best) or (r not in style and not r.startswith("cma-")):
                continue  # the best σ0 only; ablations are in the tables
            c, ls = style.get(r, ("tab:orange", "-"))
            ax.plot(GRID, x["curve"], color=c, ls=ls, lw=1.5, label=r)
        ax.set_title(name, fontsize=10)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("evaluations")
    for ax in axes[:, 0]:
        ax.set_ylabel("median fitness / optimum")
    fig.suptitle("Landscapes: median recommendation fitness over 20 seeds (best CMA-ES σ0 shown)")
    fig.tight_layout()
    p1 = out / f"landscapes_curves{suffix}.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.5))
    xs = np.arange(len(names))
    for i, s in enumerate(SIGMAS):
        r = f"cma-{s:g}"
        ax.plot(xs, [all_res[n]["rows"][r]["median"] if r in all_res[n]["rows"] else np.nan for n in names],
                "o-", label=f"CMA-ES σ0={s:g}", alpha=0.8)
    for r, m in (("pg", "ks--"), ("pgrc", "b^-"), ("oracle", "gv:")):
        ax.plot(xs, [all_res[n]["rows"][r]["median"] if r in all_res[n]["rows"] else np.nan for n in names], m,
                label=r)
    ax.set_xticks(xs, names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("median final fitness / optimum")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    p2 = out / f"landscapes_sigma0{suffix}.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return [p1, p2]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--landscapes", nargs="*", default=None, help="names (default: all)")
    ap.add_argument("--rows", nargs="*", default=ROWS, help=f"of {ROWS + EXTRA_ROWS}, or all")
    ap.add_argument("--holdout", action="store_true",
                    help="fresh draws of the same family (each landscape built from NAME/holdout): out of sample")
    ap.add_argument("--write", type=Path, default=None, help="a docs folder: write the tables into its learning.md (between the bench's markers) and the figures")
    args = ap.parse_args(argv)
    if args.rows == ["all"]:
        args.rows = ROWS + EXTRA_ROWS
    bad = [r for r in args.rows if r not in ROWS + EXTRA_ROWS + list(VARIANTS)]
    if bad:
        ap.error(f"unknown row(s) {bad}; valid: {', '.join(ROWS + EXTRA_ROWS)}")
    rows = args.rows if "pg" in args.rows else ["pg"] + args.rows
    Ls = landscapes(args.landscapes)
    if args.holdout:  # the same construction, another draw of roles, optimum, rotation and noise
        Ls = {n: make(f"{n}/holdout", *SPECS[n]) for n in Ls}
    seeds = list(range(args.seeds))
    all_res, out = {}, []
    t0 = time.perf_counter()
    for name, L in Ls.items():
        t = time.perf_counter()
        all_res[name] = study(L, rows, seeds)
        out += table(name, L, all_res[name], args.seeds) + [f"", f"({time.perf_counter() - t:.1f} s)", ""]
        print("\n".join(out[-(len(rows) + 7):]), flush=True)
    tg = targets(all_res, Ls, args.seeds)
    sw = sweep(all_res)
    fr = frontier(all_res, Ls)
    print("\n".join(["## Targets", ""] + tg + ["", "## Median final fitness, CMA-ES σ0 sweep (best σ0 in bold)", ""] + sw
                    + ["", "## Relevance rules: what they freeze and what it costs", ""] + fr))
    wall = time.perf_counter() - t0
    print(f"\nwall {wall:.0f} s for {len(Ls)} landscapes × {len(rows)} rows × {args.seeds} seeds")
    if args.write:
        args.write.mkdir(parents=True, exist_ok=True)
        suffix = "_holdout" if args.holdout else ""
        figs = figures(all_res, Ls, args.write, suffix)
        text = (["### Targets", ""] + tg + ["", "### Median final fitness and the CMA-ES σ0 sweep (best σ0 in bold)", ""]
                + sw + ["", "### Relevance rules: what they freeze and what it costs", "",
                        f"Over the landscapes with no-effect parameters ({sum(L.no_effect.any() for L in Ls.values())} "
                        f"of {len(Ls)}); a rule meets both freezing "
                        "targets on a landscape when it freezes ≥ 80 % of its no-effect and ≤ 5 % of its strong "
                        "parameters.", ""] + fr + ["", "### Per landscape", ""] + out +
                [f"wall {wall:.0f} s for {len(Ls)} landscapes × {len(rows)} rows × {args.seeds} seeds"])
        doc = args.write / "learning.md"
        body = "\n".join(text)
        begin, end = (BEGIN_HOLDOUT, END_HOLDOUT) if args.holdout else (BEGIN, END)
        if doc.exists() and begin in doc.read_text():  # replace the measured part, keep the prose
            head, rest = doc.read_text().split(begin, 1)
            tail = rest.split(end, 1)[1] if end in rest else ""
            doc.write_text(f"{head}{begin}\n{body}\n{end}{tail}")
        elif doc.exists():  # no block yet: append one
            doc.write_text(f"{doc.read_text().rstrip()}\n\n{begin}\n{body}\n{end}\n")
        else:
            doc.write_text(f"# Learning on the landscapes\n\n{begin}\n{body}\n{end}\n")
        print("wrote", doc, *figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
