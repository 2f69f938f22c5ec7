"""Reproduce §5 of Cherubini et al. (2010) in the MuJoCo soccer world: runs, figures, claims.

One command runs everything and writes paper-reproduction.md with its figures (reproduction/)
into ``--out`` (default outputs/paper-reproduction/; ``--out docs/reports`` rewrites the docs' page): the
starts on fresh seeds, the analogs of Fig. 3 (PG over three layers), Fig. 4 (PG-RC against PG at layer 3), Fig. 5 (the kick at four evaluations of layer-3 learning,
rendered offscreen as a strip and a GIF per strategy), Fig. 6 (gradient and relevance of θ_BK,3,
θ_BK,13, θ_BK,24), Fig. 7 (the shifted world, ``attack_left_shifted``: a start learned in the
nominal world, learned further at layer 3 for S4 in 120 evaluations of 2 experiments), the
learning gains over the start and the table of the paper's claims.

    MUJOCO_GL=egl python experiments/reproduce_paper.py                 # 10 seeds, the paper's budgets
    MUJOCO_GL=egl python experiments/reproduce_paper.py --seeds 3       # fewer seeds
    MUJOCO_GL=egl python experiments/reproduce_paper.py --experiment learn --crn-seeds 0   # pgrc's protocol
    MUJOCO_GL=egl python experiments/reproduce_paper.py --seeds 1 --budget-factor 0.3 --final-repeats 2 \\
        --fresh 2 --out /tmp/repro                                      # a smoke run (about a minute)

Every run directory (``--runs``, default outputs/reproduce/) is a normal pgrc run; ``--reuse``
skips the runs whose results.json is already there, so the report can be rebuilt from them.
θ_BK,j is the j-th parameter of the kick group (paper order: k1's tilt1, pan, tilt2, FL J1, FL J3,
FR J1, FR J3, then k2's, k3's, hold_1, hold_2; θ_BK,24 the added unused parameter):
θ_BK,3 = kick.k1_tilt2 (the initial head tilt), θ_BK,13 = kick.k2_fr_j1 (a mid-kick leg position).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from pgrc.commands.bench import Study, shared  # noqa: E402
from pgrc.config import RunConfig, section  # noqa: E402
from pgrc.runs.journal import read_jsonl  # noqa: E402
from pgrc.runs.records import experiment_seed  # noqa: E402
from pgrc.plugins import load_registry  # noqa: E402
from pgrc.stats import band, half_ci95  # noqa: E402

shared(__file__)  # experiments/_common.py, importable by name
from _common import (WEIGHTS, Evaluate, compose, evaluations_earlier, fmt, on_grid, run_once, session_curve,  # noqa: E402
                     start_values, summarize)


STUDY = Study(
    doc="Section 5 of the paper reproduced in the soccer world: runs, figures, the claims' table",
    smoke=["--seeds", "1", "--budget-factor", "1.2", "--learn-layers", "3", "--repeats", "1", "--final-repeats", "1",
           "--fresh", "1", "--workers", "2", "--algorithms", "pg,pgrc", "--crn-seeds", "1", "--shifted-seeds", "0",
           "--film", "S4"],
    expect="paper-reproduction.md", seeds="--seeds", workers="--workers", out="--out",
)

KICK_ORDER = [f"k{k}_{j}" for k in (1, 2, 3) for j in ("tilt1", "pan", "tilt2", "fl_j1", "fl_j3", "fr_j1", "fr_j3")] + [
    "hold_1", "hold_2", "unused"]
FIG6 = {"θ_BK,3": "kick.k1_tilt2", "θ_BK,13": "kick.k2_fr_j1", "θ_BK,24": "kick.unused"}
MID_LEGS = ["kick.k2_fl_j1", "kick.k2_fl_j3", "kick.k2_fr_j1", "kick.k2_fr_j3"]
HEAD_TILTS = [f"kick.k{k}_{j}" for k in (1, 2, 3) for j in ("tilt1", "tilt2")]
ALG_LABEL = {"pg": "PG", "pgrc": "PG-RC", "cmaes": "CMA-ES"}
#: the starts' table: its row name → the named start (``{s}``: the strategy)
STARTS = {"default": "default", "tuned": "tuned", "reference": "reference", "best": "best_{s}"}
#: what ``--experiment`` changes: the runs' names, the report's file and figures, how the protocol is named
PRESETS = {
    "paper": {"prefix": "", "report": "paper-reproduction.md", "figures": "reproduction",
              "protocol": "the paper's protocol (`experiment=paper`: every experiment its own seed, each layer on its own terms)",
              "title": "paper protocol"},
    "learn": {"prefix": "learn-", "report": "paper-reproduction-learn.md", "figures": "reproduction-learn",
              "protocol": "pgrc's protocol (`experiment=learn`: common random numbers, every layer on its strategies' "
                          "whole chains, `fitness.whole_chain=true`)",
              "title": "pgrc's protocol, `experiment=learn`"},
}


# -- configs and runs ------------------------------------------------------------------------------


def available_algorithms() -> set[str]:
    return set(load_registry().optimizers.names())


# -- figures -----------------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_curves(groups: dict[str, list[Path]], strategies: list[str], layers, path: Path, title: str) -> dict:
    """One panel per strategy, one line (mean ± 95 %) per algorithm; returns the mean curves."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(strategies), figsize=(3.2 * len(strategies), 3.0), sharey=True, squeeze=False)
    means = {}
    for ax, s in zip(axes[0], strategies):
        for alg, dirs in groups.items():
            curves = [session_curve(d, s, layers) for d in dirs]
            curves = [c for c in curves if len(c[0])]
            if not curves:
                continue
            grid, rows = on_grid(curves)
            m, h = band(rows)
            means[(alg, s)] = (grid, m)
            ax.plot(grid, m, label=ALG_LABEL.get(alg, alg))
            ax.fill_between(grid, m - h, m + h, alpha=0.25)
        ax.set_title(s)
        ax.set_xlabel("evaluations")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("center fitness")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return means


def fig_relevance(run_dir: Path, strategy: str, path: Path, threshold: float | None, label: str) -> dict[str, Any]:
    """Gradient component and relevance of θ_BK,3/13/24 at layer 3, freeze points circled."""
    plt = _plt()
    iters = [r for r in read_jsonl(run_dir / "iterations.jsonl") if r["layer"] == 3 and strategy in r["strategies"]]
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    frozen_at = {}
    for (tag, name), color in zip(FIG6.items(), ("tab:green", "tab:red", "tab:blue")):
        x = [r["evaluations_used"] for r in iters if name in r["gradient"]]
        g = [r["gradient"][name] for r in iters if name in r["gradient"]]
        rel = [r["relevance"].get(name) for r in iters if name in r["gradient"]]
        ax.plot(x, g, color=color, ls="--", alpha=0.6, lw=1)
        ax.plot(x, [np.nan if v is None else v for v in rel], color=color, lw=1.8, label=f"{tag} ({name.split('.')[1]})")
        f = next((r for r in iters if name in r["frozen"]), None)
        if f is not None:
            frozen_at[tag] = f["iteration"]
            v = f["relevance"].get(name)
            ax.plot([f["evaluations_used"]], [v if v is not None else 0.0], "o", mfc="none", mec=color, ms=11, mew=2)
        else:
            frozen_at[tag] = None
    if threshold is not None:
        ax.axhline(threshold, color="k", lw=1)
    ax.set_xlabel(f"layer-3 evaluations ({strategy})")
    ax.set_ylabel("gradient (dashed), relevance (solid)")
    ax.set_title(f"{label}: relevance of three kick parameters; circles: frozen; line: threshold", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return frozen_at


def fig_bars(values: dict[str, dict[str, float]], path: Path, ylabel: str, title: str) -> None:
    plt = _plt()
    names = list(next(iter(values.values())).keys())
    fig, ax = plt.subplots(figsize=(6.4, 3.0))
    w = 0.8 / len(values)
    for i, (label, row) in enumerate(values.items()):
        ax.bar(np.arange(len(names)) + i * w, [row[n] for n in names], w, label=label)
    ax.set_xticks(np.arange(len(names)) + w * (len(values) - 1) / 2, names)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- Fig. 5: the kick rendered -----------------------------------------------------------------------


def _filming(behavior, film: "_Film"):
    """The same behavior object, rendering the world every few ticks while it acts (reads only):
    its class stays the plugin's own, so the scenario's checks see the real behavior."""
    start, act, done = behavior.start, behavior.act, behavior.done

    def filmed_start(world, params, rng):
        film.begin(world)
        return start(world, params, rng)

    def filmed_act(world, rng):
        film.maybe(world)
        return act(world, rng)

    def filmed_done(world):
        d = done(world)
        if d:
            film.grab(world)
        return d

    behavior.start, behavior.act, behavior.done = filmed_start, filmed_act, filmed_done
    return behavior


class _Film:
    def __init__(self, width=400, height=300, every=4) -> None:
        self.w, self.h, self.every = width, height, every
        self.frames: list[np.ndarray] = []
        self.times: list[float] = []
        self.renderer = None
        self.n = 0

    def begin(self, world) -> None:
        import mujoco

        if self.renderer is None:
            self.renderer = mujoco.Renderer(world.model, self.h, self.w)
        x, y, heading = world.robot_pose()
        self.cam = mujoco.MjvCamera()
        self.cam.lookat[:] = (x + 0.35 * math.cos(heading), y + 0.35 * math.sin(heading), 0.08)
        self.cam.distance, self.cam.elevation = 1.1, -22.0
        self.cam.azimuth = math.degrees(heading) + 110.0  # from the robot's front left
        self.n = 0
        self.grab(world)

    def maybe(self, world) -> None:
        self.n += 1
        if self.n % self.every == 0:
            self.grab(world)

    def grab(self, world) -> None:
        self.renderer.update_scene(world.data, self.cam)
        self.frames.append(self.renderer.render().copy())
        self.times.append(world.time)

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()


def film_kick(scenario, registry, chain: list[str], params: dict[str, float], seed: int) -> tuple[list[np.ndarray], dict]:
    """Re-run one recorded experiment (same seed, same params) filming its kick phase."""
    from pgrc.params import split_groups

    world_name = scenario.world
    behaviors = [registry.behavior(b, world_name)() for b in chain]
    film = _Film()
    behaviors[-1] = _filming(behaviors[-1], film)
    trace = scenario.run(behaviors, split_groups(params), np.random.default_rng(seed))
    film.close()
    terms = {t: float(registry.term(t, world_name)().score(trace)) for t in WEIGHTS}
    return film.frames, {"fitness": sum(terms.values()), "terms": terms, "summary": trace.data.get("summary", {})}


def _label(img: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    d.rectangle([0, 0, im.width, 18], fill=(0, 0, 0))
    d.text((4, 3), text, fill=(255, 255, 255))
    return np.asarray(im)


def fig_kicks(run_dir: Path, res: dict, strategy: str, out: Path, registry) -> dict[str, Any]:
    """Four layer-3 center evaluations (first, two between, best) re-run and filmed: strip + GIF."""
    from PIL import Image

    evals = [e for e in read_jsonl(run_dir / "evaluations.jsonl")
             if e["layer"] == 3 and e["role"] == "center" and strategy in e["strategies"] and e["status"] == "ok"
             and (e["experiments"][0].get("summary") or {}).get("kick_outcome") == "done"]  # its first experiment kicked
    if not evals:
        return {}
    best = max(range(len(evals)), key=lambda i: evals[i]["fitness"])
    picks = sorted({0, best // 3, (2 * best) // 3, best}) if best >= 3 else sorted({0, len(evals) // 3, 2 * len(evals) // 3, len(evals) - 1})
    scen_cfg = res["config"]["scenario"]
    scenario = registry.scenario(scen_cfg["name"])(**scen_cfg.get("options", {}))
    chain = res["strategies"][strategy]["behaviors"]
    rows, gif, info = [], [], []
    for i in picks:
        e = evals[i]
        frames, got = film_kick(scenario, registry, chain, e["params"], e["experiments"][0]["seed"])
        if not frames:
            continue
        want = e["experiments"][0]["fitness"]
        info.append({"index": e["index"], "iteration": e["iteration"], "fitness": e["fitness"], "replayed": got["fitness"],
                     "recorded": want, "goal": bool(got["summary"].get("goal")), "travel": got["summary"].get("ball_travel")})
        tag = f"{strategy} eval {e['index']} (it {e['iteration']}) F={want:.2f}"
        sel = [frames[int(round(k * (len(frames) - 1) / 3))] for k in range(4)]
        rows.append(np.concatenate([_label(f, tag) if j == 0 else f for j, f in enumerate(sel)], axis=1))
        gif += [_label(f, tag) for f in frames[::2]]
    if not rows:
        return {}
    strip = np.concatenate(rows, axis=0)
    out.mkdir(parents=True, exist_ok=True)
    Image.fromarray(strip).save(out / f"fig5_{strategy}.png", optimize=True)
    ims = [Image.fromarray(f) for f in gif]
    ims[0].save(out / f"fig5_{strategy}.gif", save_all=True, append_images=ims[1:], duration=60, loop=0)
    return {"picks": info, "strip": f"fig5_{strategy}.png", "gif": f"fig5_{strategy}.gif"}


# -- the report --------------------------------------------------------------------------------------


def first_center(run_dir: Path, strategy: str) -> float:
    e = next(e for e in read_jsonl(run_dir / "evaluations.jsonl")
             if e["layer"] == 3 and e["role"] == "center" and e["iteration"] == 0 and strategy in e["strategies"])
    return float(e["fitness"])


def layer3_frozen(res: dict, strategy: str) -> list[str]:
    return list(res["strategies"][strategy]["layers"].get("3", {}).get("frozen", []))


def frozen_iteration(run_dir: Path, strategy: str, name: str) -> int | None:
    for r in read_jsonl(run_dir / "iterations.jsonl"):
        if r["layer"] == 3 and strategy in r["strategies"] and name in r["frozen"]:
            return int(r["iteration"])
    return None


def contiguity_pairs(run_dir: Path) -> dict[int, set[tuple[str, str]]]:
    """Per layer, the pairs of sessions (by their strategies) whose points were tried on each other."""
    out: dict[int, set] = {}
    names = {}
    for r in read_jsonl(run_dir / "iterations.jsonl"):
        names[r["session"]] = "+".join(r["strategies"])
    for r in read_jsonl(run_dir / "iterations.jsonl"):
        for w in r.get("cluster") or []:
            out.setdefault(r["layer"], set()).add(tuple(sorted((names[r["session"]], names.get(w, w)))))
    return out


def adopted_contiguity(run_dir: Path) -> int:
    """Contiguity trials that beat the session's center (the point was adopted)."""
    evals = read_jsonl(run_dir / "evaluations.jsonl")
    centers = {(e["session"], e["iteration"]): e["fitness"] for e in evals if e["role"] == "center"}
    return sum(1 for e in evals if e["role"] == "contiguity" and e["fitness"] > centers.get((e["session"], e["iteration"]), math.inf))


def against_start(runs: dict, algs: list[str], strategies: list[str]) -> list[str]:
    """Per algorithm and strategy: results re-evaluating below their start, optimism, and PG-RC − PG
    paired by seed (the #11 targets: ≤ 5 % worse than start)."""
    L = ["## Results against their starts, and optimism", "",
         "Worse = the learned result re-evaluates below the strategy's start ⁰X on the same fresh seeds "
         "(results.json `worse_than_start`); optimism = the fitness the learner believed (its race mean) minus "
         "the fresh-seed fitness (`optimism`), mean over runs.", "",
         "| algorithm | strategy | worse than start | optimism | mean gain F − F_start |", "| --- | --- | --- | --- | --- |"]
    for a in algs:
        worse = n_all = 0
        for s in strategies:
            rs = [r["strategies"][s] for _, r in runs[a] if r["strategies"][s].get("fitness") is not None]
            w = sum(bool(x.get("worse_than_start")) for x in rs)
            worse, n_all = worse + w, n_all + len(rs)
            opt = [x["optimism"] for x in rs if x.get("optimism") is not None]
            gain = [x["gain"] for x in rs if x.get("gain") is not None]
            L.append(f"| {ALG_LABEL.get(a, a)} | {s} | {w}/{len(rs)} | {fmt(float(np.mean(opt)) if opt else None)} | "
                     f"{fmt(float(np.mean(gain)) if gain else None)} |")
        if n_all:
            L.append(f"| {ALG_LABEL.get(a, a)} | all | **{worse}/{n_all} ({worse / n_all:.0%})** (target ≤ 5 %) | | |")
    if "pg" in algs and "pgrc" in algs:
        by_seed = {a: {r["seed"]: r for _, r in runs[a]} for a in ("pg", "pgrc")}
        common = sorted(set(by_seed["pg"]) & set(by_seed["pgrc"]))
        L += ["", f"PG-RC − PG, final fresh-seed fitness paired by run seed ({len(common)} seeds; t over the seeds):", "",
              "| strategy | PG | PG-RC | mean difference | 95 % CI | PG-RC ahead |", "| --- | --- | --- | --- | --- | --- |"]
        for s in strategies:
            d = [(by_seed["pgrc"][k]["strategies"][s]["fitness"], by_seed["pg"][k]["strategies"][s]["fitness"]) for k in common]
            d = [(x, y) for x, y in d if x is not None and y is not None]
            if not d:
                continue
            diff = np.array([x - y for x, y in d])
            half = half_ci95(diff)
            L.append(f"| {s} | {np.mean([y for _, y in d]):.3f} | {np.mean([x for x, _ in d]):.3f} | {diff.mean():+.3f} | "
                     f"± {fmt(half)} | {int((diff > 0).sum())}/{len(diff)} |")
    return L + [""] + race_winners(runs, algs) + handoff(runs, algs)


def handoff(runs: dict, algs: list[str]) -> list[str]:
    """What layers 1 and 2 hand to layer 3, from the layer-3 races (results.json ``race``: every
    candidate on the same fresh seeds): ⁰X (the chain start), the layer-3 session's own start (⁰X
    with the gait and control that layers 1–2 learned), and the optimizer's recommendation at the
    session's end; medians over the run seeds, and the seeds whose layer-3 start is below ⁰X."""
    L = ["What layers 1–2 hand to layer 3: the layer-3 race's means (its candidates on the same fresh seeds), "
         "medians over the run seeds; *below ⁰X*: the seeds whose layer-3 start (⁰X with layers 1–2's gait "
         "and control) is below ⁰X in that race:", "",
         "| algorithm | strategy | ⁰X | layer-3 start | below ⁰X | recommendation at the end | chosen: ⁰X / other |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
    for a in algs:
        per: dict[str, list[dict]] = {}
        for _, r in runs[a]:
            for name, st in r["strategies"].items():
                race = {c["candidate"]: c for c in (st.get("layers", {}).get("3", {}) or {}).get("race") or []}
                if "start" in race and "chain start" not in race:
                    # a race names a point once: ⁰X is not raced apart where it is the session's start
                    # (layers 1–2 handed it on unchanged, or did not learn)
                    race["chain start"] = race["start"]
                if "chain start" in race:
                    per.setdefault(name, []).append(race)
        for name, races in sorted(per.items()):
            med = lambda k: float(np.median([x[k]["fitness"] for x in races if k in x])) \
                if any(k in x for x in races) else math.nan
            below = sum(x["start"]["fitness"] < x["chain start"]["fitness"] for x in races if "start" in x)
            n_start = sum("start" in x for x in races)
            kept = sum(x["chain start"].get("chosen", False) for x in races)
            L.append(f"| {ALG_LABEL.get(a, a)} | {name} | {fmt(med('chain start'))} | {fmt(med('start'))} | "
                     f"{below}/{n_start} | {fmt(med('recommendation'))} | {kept} / {len(races) - kept} |")
    return L + [""]


def race_winners(runs: dict, algs: list[str]) -> list[str]:
    """What each session's race kept, by algorithm and layer (results.json ``race`` entries): the
    incumbent (the session's start, or ⁰X in a chain's last session), the optimizer's
    recommendation (PG: the mean of its last 3 centers) or one of its best noisy centers."""
    kinds = ["chain start", "start", "recommendation", "a best center"]
    L = ["What the races kept, sessions counted once per strategy and layer (the incumbent is the session's "
         "start; at layer 3 ⁰X, the chain start, is a challenger where it differs from it):", "", "| algorithm | layer | " + " | ".join(kinds) + " |",
         "| --- | --- | " + " | ".join("---" for _ in kinds) + " |"]
    for a in algs:
        for layer in ("1", "2", "3"):
            n = dict.fromkeys(kinds, 0)
            for _, r in runs[a]:
                for st in r["strategies"].values():
                    for c in (st.get("layers", {}).get(layer, {}) or {}).get("race") or []:
                        if c.get("chosen"):
                            k = c["candidate"]
                            n[k if k in n else "a best center"] += 1
            if sum(n.values()):
                L.append(f"| {ALG_LABEL.get(a, a)} | {layer} | " + " | ".join(str(n[k]) for k in kinds) + " |")
    return L + [""]


def verdict(ok: bool | None, part: bool = False) -> str:
    if ok is None:
        return "not measured"
    return "holds" if ok else ("holds in part" if part else "does not hold")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="run seeds per algorithm (paper protocol runs)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--budget-factor", type=float, default=10.0, help="evaluations per learned parameter (paper 10)")
    ap.add_argument("--final-repeats", type=int, default=10, help="fresh seeds re-evaluating each strategy's best")
    ap.add_argument("--fresh", type=int, default=20, help="fresh seeds for the starts' table")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=2, help="experiments per evaluation (paper 2)")
    ap.add_argument("--learn-layers", default="all", help="layers learned in the nominal runs: all (paper) or e.g. 3")
    ap.add_argument("--algorithms", default="pg,pgrc,cmaes", help="those registered are run (cmaes if present)")
    ap.add_argument("--shifted-seeds", type=int, default=None, help="seeds of the shifted-world runs (default --seeds)")
    ap.add_argument("--shifted-from", default="pg", help="whose nominal S4 result the shifted runs start from (pg | pgrc)")
    ap.add_argument("--shifted-algorithms", default="pg,pgrc", help="algorithms compared in the shifted world")
    ap.add_argument("--film", default="S1,S2,S3,S4,S5", help="strategies whose layer-3 kicks are filmed (Fig. 5)")
    ap.add_argument("--runs", type=Path, default=Path("outputs/reproduce"))
    ap.add_argument("--out", type=Path, default=Path("outputs/paper-reproduction"),
                    help="where paper-reproduction.md and reproduction/ go (the docs' copy: --out docs/reports; "
                         "--experiment learn: paper-reproduction-learn.md and reproduction-learn/)")
    ap.add_argument("--crn-seeds", type=int, default=0,
                    help="also run PG-RC with common_random_numbers=true on the first N seeds (compared paired by seed)")
    ap.add_argument("--reuse", action="store_true", help="reuse finished run directories")
    ap.add_argument("--experiment", default="paper", choices=sorted(PRESETS),
                    help="the preset of every run: paper (the paper's protocol) or learn (pgrc's: common random "
                         "numbers, whole-chain layers); learn's report is paper-reproduction-learn.md")
    args = ap.parse_args(argv)
    if args.experiment != "paper" and args.crn_seeds:
        ap.error(f"--crn-seeds: experiment={args.experiment} already runs common random numbers; give --crn-seeds 0")
    wall0 = time.perf_counter()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    known = available_algorithms()
    algs = [a for a in args.algorithms.split(",") if a in known]
    skipped = [a for a in args.algorithms.split(",") if a not in known]
    preset = PRESETS[args.experiment]
    figdir = args.out / preset["figures"]
    figdir.mkdir(parents=True, exist_ok=True)
    bf = args.budget_factor
    common = [f"experiment={args.experiment}", f"budget.factor={bf}", f"final.repeats={args.final_repeats}", "evaluator=process",
              f"evaluator.workers={args.workers}", f"repeats={args.repeats}"]
    nominal = common + ([] if args.learn_layers == "all" else [f"layers=[{args.learn_layers}]"])
    registry = load_registry()
    strategies = list(compose(common[:1]).strategies)

    # 1. the starts on the same fresh seeds
    base = compose(common)
    scen = section(base.scenario, "scenario")
    goal_line = dict(scen.get("options") or {}).get("goal_line")
    fresh = [10_000 + i for i in range(args.fresh)]
    ev = Evaluate(scen["name"], dict(scen.get("options") or {}), args.workers)
    starts_cache = args.runs / f"starts-{args.fresh}-seeds.json"
    starts = json.loads(starts_cache.read_text()) if args.reuse and starts_cache.is_file() else {}
    if any(st not in starts or set(starts[st]) != set(strategies) for st in STARTS):  # what the cache lacks
        for st in STARTS:
            if st in starts and set(starts[st]) == set(strategies):
                continue
            named = {s: start_values(compose(common), STARTS[st].format(s=s)) for s in strategies}
            starts[st] = {s: summarize(ev(base.strategies[s], named[s], fresh)) for s in strategies}
        args.runs.mkdir(parents=True, exist_ok=True)
        starts_cache.write_text(json.dumps(starts, indent=1))
    default_values = start_values(compose(common), "default")

    # 2. the paper protocol, every algorithm, every seed
    runs: dict[str, list[tuple[Path, dict]]] = {a: [] for a in algs}
    for seed in seeds:  # seed by seed: an interrupted study still pairs the algorithms (rerun with --reuse)
        for alg in algs:
            runs[alg].append(run_once(f"{preset['prefix']}{alg}-s{seed}", nominal + [f"algorithm={alg}", f"seed={seed}"], args.runs, args.reuse))

    crn_runs = [run_once(f"pgrc-crn-s{seed}", nominal + ["algorithm=pgrc", f"seed={seed}", "common_random_numbers=true"],
                         args.runs, args.reuse) for seed in seeds[: args.crn_seeds]] if "pgrc" in algs else []

    # 3. gains over the start on each run's own final seeds (paired), goals
    gains: dict[str, dict[str, list[float]]] = {}
    goals: dict[str, dict[str, list[tuple[int, int, int]]]] = {}
    for alg in algs:
        gains[alg], goals[alg] = {s: [] for s in strategies}, {s: [] for s in strategies}
        for run_dir, res in runs[alg]:
            n = args.final_repeats
            cache_path = run_dir / "start_on_final_seeds.json"  # the start on this run's final seeds
            cache = json.loads(cache_path.read_text()) if cache_path.is_file() else {}
            for si, s in enumerate(strategies):
                e = res["strategies"][s]
                if e.get("reevaluation") is None:
                    continue
                fs = [experiment_seed(res["seed"], 0, si, 0, "final", 0, r) for r in range(n)]
                if s not in cache:
                    cache[s] = ev(base.strategies[s], default_values, fs)
                st = summarize(cache[s])
                learned = summarize(e["reevaluation"]["experiments"])
                gains[alg][s].append(learned["F"] / st["F"] - 1.0)
                goals[alg][s].append((learned["goals"], st["goals"], n))
            cache_path.write_text(json.dumps(cache))
    ev.close()

    # 4. the shifted world: a nominal PG-RC S4 result learned further at layer 3, PG against PG-RC
    shifted_seeds = seeds[: args.shifted_seeds] if args.shifted_seeds is not None else seeds
    shifted: dict[str, list[tuple[Path, dict]]] = {}
    src_alg = args.shifted_from if args.shifted_from in runs else algs[0]
    s4 = compose(common[:1]).strategies["S4"]

    def only_s4(cfg: RunConfig) -> None:
        cfg.strategies = {"S4": list(s4)}
        cfg.scenario = {"name": "attack_left_shifted", "options": {"goal_line": goal_line} if goal_line is not None else {}}

    for alg in [a for a in args.shifted_algorithms.split(",") if a in known]:
        shifted[alg] = []
        for i, seed in enumerate(shifted_seeds):
            src = runs[src_alg][i % len(runs[src_alg])][0]
            ov = common[:1] + [f"budget.factor={5.0 * bf / 10.0}", f"final.repeats={args.final_repeats}", "evaluator=process",
                               f"evaluator.workers={args.workers}", f"algorithm={alg}", f"seed={seed}", "layers=[3]",
                               f"start.from={src}:S4"]
            shifted[alg].append(run_once(f"{preset['prefix']}shifted-{alg}-s{seed}", ov, args.runs, args.reuse, edit=only_s4))

    # 5. figures
    dirs = {a: [d for d, _ in runs[a]] for a in algs}
    fig3 = fig_curves({a: dirs[a] for a in algs if a == "pg"}, strategies, (1, 2, 3), figdir / "fig3_pg_three_layers.png",
                      f"Fig. 3 analog: PG over layers 1-3, mean and 95 % band over {len(seeds)} seeds")
    means4 = fig_curves(dirs, strategies, (3,), figdir / "fig4_layer3.png",
                        f"Fig. 4 analog: layer 3, {', '.join(ALG_LABEL.get(a, a) for a in algs)} ({len(seeds)} seeds)")
    means7 = fig_curves({a: [d for d, _ in shifted[a]] for a in shifted}, ["S4"], (3,), figdir / "fig7_shifted.png",
                        f"Fig. 7 analog: S4 layer 3 in the shifted world from the nominal {ALG_LABEL.get(args.shifted_from, args.shifted_from)} result ({len(shifted_seeds)} seeds)")
    fig6 = {}
    rel_src = runs["pgrc"][0] if "pgrc" in runs else None
    if rel_src is not None:
        acfg = rel_src[1]["config"]["algorithm"]
        thr = acfg.get("evidence_threshold") if acfg.get("relevance_rule") == "evidence" else acfg.get("relevance_threshold")
        fig6 = fig_relevance(rel_src[0], "S2", figdir / "fig6_relevance.png", thr, f"PG-RC seed {rel_src[1]['seed']}, S2")
    film_src = rel_src if rel_src is not None else runs[algs[0]][0]
    films = {s: fig_kicks(film_src[0], film_src[1], s, figdir, registry) for s in args.film.split(",") if s}

    # 6. claims
    final = {a: {s: [r["strategies"][s]["fitness"] for _, r in runs[a] if r["strategies"][s]["fitness"] is not None]
                 for s in strategies} for a in algs}
    mean_final = {a: {s: float(np.mean(v)) if v else math.nan for s, v in final[a].items()} for a in algs}
    rank = {a: sorted(strategies, key=lambda s: -mean_final[a][s]) for a in algs}
    claims = []
    if "pg" in algs:
        top2 = set(rank["pg"][:2])
        claims.append(("S1 and S4 best under PG", "S1, S4", f"best two: {', '.join(rank['pg'][:2])}",
                       verdict(top2 == {"S1", "S4"}, part=bool(top2 & {"S1", "S4"}))))
    if "pg" in algs and "pgrc" in algs:
        rel = {s: mean_final["pgrc"][s] / mean_final["pg"][s] - 1 for s in strategies}
        wins = [s for s in strategies if rel[s] > 0]
        claims.append(("PG-RC beats PG on all five strategies (S3 +35 %, S5 +21 %)", "5/5; S3 +35 %, S5 +21 %",
                       f"{len(wins)}/5; " + ", ".join(f"{s} {rel[s]:+.0%}" for s in strategies),
                       verdict(len(wins) == 5, part=len(wins) > 0)))
        claims.append(("S4 best under PG-RC", "S4", f"best: {rank['pgrc'][0]}", verdict(rank["pgrc"][0] == "S4")))
        nfro = {s: [len(layer3_frozen(r, s)) for _, r in runs["pgrc"]] for s in strategies}
        share = float(np.mean([np.mean(v) for v in nfro.values()])) / 24
        claims.append(("about 50 % of the kick parameters frozen (11 for S1, 13 for S4)", "≈ 50 %; S1 11, S4 13 of 24",
                       f"{share:.0%}; S1 {np.mean(nfro['S1']):.1f}, S4 {np.mean(nfro['S4']):.1f} of 24 (mean)",
                       verdict(0.35 <= share <= 0.65, part=share > 0.2)))
        early = {s: [frozen_iteration(d, s, "kick.unused") for d, _ in runs["pgrc"]] for s in strategies}
        flat = [it for its in early.values() for it in its]
        n_early = sum(1 for it in flat if it is not None and it <= 5)
        runs_ok = sum(1 for i in range(len(runs["pgrc"])) if all(early[s][i] is not None and early[s][i] <= 5 for s in strategies))
        claims.append(("θ_BK,24 frozen early", "at the beginning",
                       f"within 5 layer-3 iterations in {n_early}/{len(flat)} sessions, in every strategy of {runs_ok}/"
                       f"{len(runs['pgrc'])} runs (iterations: " + "; ".join(f"{s} {v}" for s, v in early.items()) + ")",
                       verdict(n_early == len(flat), part=n_early > 0)))
        fr = lambda names: float(np.mean([np.mean([n in layer3_frozen(r, s) for n in names]) for _, r in runs["pgrc"]  # noqa: E731
                                          for s in ("S1", "S2", "S4", "S5")]))
        mid, tilt = fr(MID_LEGS), fr(HEAD_TILTS)
        claims.append(("mid-kick leg positions irrelevant, head tilts relevant", "legs at k2 frozen, tilts kept",
                       f"k2 legs frozen {mid:.0%}, head tilts frozen {tilt:.0%} (S1, S2, S4, S5)",
                       verdict(mid > 0.5 and tilt < 0.5, part=mid > tilt)))
        pairs = {}
        for d, _ in runs["pgrc"]:
            for layer, ps in contiguity_pairs(d).items():
                pairs.setdefault(layer, set()).update(ps)
        adopted = sum(adopted_contiguity(d) for d, _ in runs["pgrc"])
        used = sorted(f"L{l}: " + "; ".join(sorted(f"{a}~{b}" for a, b in ps)) for l, ps in pairs.items())
        claims.append(("contiguity used between S1, S2, S3 and between S1, S4, S5", "yes",
                       (" | ".join(used) or "no contiguous sessions") + f"; {adopted} points adopted",
                       verdict(bool(pairs) and adopted > 0, part=bool(pairs))))
        ahead = evaluations_earlier(means4, strategies)
        vals = [v for v in ahead.values() if v is not None]
        claims.append(("the same fitness reached 145 evaluations earlier", "145 evaluations",
                       ", ".join(f"{s} {v if v is not None else 'never'}" for s, v in ahead.items()),
                       # holds: a median lead of at least half the paper's 145, on every strategy measured
                       verdict(bool(vals) and statistics.median(vals) >= 145 / 2 and len(vals) == len(ahead),
                               part=bool(vals) and max(vals) > 0)))
    if shifted.get("pg") and shifted.get("pgrc"):
        fpg = [r["strategies"]["S4"]["fitness"] for _, r in shifted["pg"]]
        frc = [r["strategies"]["S4"]["fitness"] for _, r in shifted["pgrc"]]
        kept = [24 - len(layer3_frozen(r, "S4")) for _, r in shifted["pgrc"]]
        claims.append(("on the 'real' robot PG-RC beats PG, 13 of 24 parameters kept", "PG-RC > PG; 13 of 24",
                       f"PG-RC {np.mean(frc):.3f} vs PG {np.mean(fpg):.3f}; {np.mean(kept):.1f} of 24 kept",
                       verdict(np.mean(frc) > np.mean(fpg), part=False)))

    # 7. write
    wall = time.perf_counter() - wall0
    md = report(args, seeds, algs, skipped, starts, runs, gains, goals, mean_final, claims, fig6, films, shifted,
                goal_line, wall, shifted_seeds, crn_runs)
    (args.out / preset["report"]).write_text(md)
    print(md)
    print(f"wrote {args.out / preset['report']} in {wall:.0f} s")


def crn_section(runs: dict, crn_runs: list, strategies: list[str]) -> list[str]:
    """PG-RC with common random numbers against PG-RC without, paired by run seed."""
    off = {r["seed"]: r for _, r in runs.get("pgrc", [])}
    on = {r["seed"]: r for _, r in crn_runs}
    common = sorted(set(off) & set(on))
    if not common:
        return []
    L = ["## Common random numbers (PG-RC)", "",
         f"`common_random_numbers=true`: the policies of an iteration share their experiment seeds (and the prefix "
         f"cache, `SpeedSettings.prefix`, then restores their approach and control instead of simulating them). "
         f"PG-RC with it against PG-RC without, paired by run seed ({len(common)} seeds):", "",
         "| strategy | CRN off | CRN on | mean difference | 95 % CI | on ahead | worse than start off / on |",
         "| --- | --- | --- | --- | --- | --- | --- |"]
    for s in strategies:
        a = np.array([off[k]["strategies"][s]["fitness"] for k in common], float)
        b = np.array([on[k]["strategies"][s]["fitness"] for k in common], float)
        d = b - a
        half = half_ci95(d)
        w_off = sum(bool(off[k]["strategies"][s].get("worse_than_start")) for k in common)
        w_on = sum(bool(on[k]["strategies"][s].get("worse_than_start")) for k in common)
        L.append(f"| {s} | {a.mean():.3f} | {b.mean():.3f} | {d.mean():+.3f} | ± {fmt(half)} | {int((d > 0).sum())}/{len(d)} | "
                 f"{w_off} / {w_on} |")
    best_off = [off[k]["best"]["fitness"] for k in common]
    best_on = [on[k]["best"]["fitness"] for k in common]
    w_off = [off[k]["wall_time"] for k in common]
    w_on = [on[k]["wall_time"] for k in common]
    L += ["", f"Best strategy per run: {np.mean(best_off):.3f} off, {np.mean(best_on):.3f} on (mean). Wall time per run: "
              f"{np.mean(w_off):.0f} s off, {np.mean(w_on):.0f} s on (mean; {np.mean(w_off) / np.mean(w_on):.2f}×; run one "
              "after the other on the same machine, not side by side: `experiments/bench_protocol.py` measures the "
              "ratio back to back).", ""]
    return L


def report(args, seeds, algs, skipped, starts, runs, gains, goals, mean_final, claims, fig6, films, shifted,
           goal_line, wall, shifted_seeds, crn_runs=()) -> str:
    cmd = "python experiments/reproduce_paper.py " + " ".join(sys.argv[1:])
    run_wall = sum(r["wall_time"] for a in algs for _, r in runs[a]) + sum(r["wall_time"] for rs in shifted.values() for _, r in rs)
    preset = PRESETS[args.experiment]
    fig = preset["figures"]
    whole = any(((r.get("config") or {}).get("fitness") or {}).get("whole_chain") for a in algs for _, r in runs[a])
    L = ["# The paper's §5 reproduced in the MuJoCo soccer world" + ("" if args.experiment == "paper" else f", {preset['title']}"), "",
         f"Made by `MUJOCO_GL=egl {cmd.strip()}` in **{wall / 60:.1f} min** of wall time "
         f"(+ {run_wall / 60:.0f} min of learning runs, their own wall times summed{', reused' if args.reuse else ''}) "
         f"({len(seeds)} seed(s): {seeds[0]}–{seeds[-1]}; budget.factor {args.budget_factor:g}; {args.workers} worker(s) on a "
         f"shared 2-core machine: timings are upper bounds). Algorithms: {', '.join(ALG_LABEL.get(a, a) for a in algs)}"
         + (f" (not registered, skipped: {', '.join(skipped)})" if skipped else "") + f". Goal line at y = {goal_line} m "
         "(docs/soccer-world.md, \"Goal distance\"). F = f_WG + f_BC + f_BK (paper eq. 2, unit weights). "
         f"Every run: {preset['protocol']}, from the first try ⁰X.", ""]
    L += ["## The starts on the same fresh seeds", "",
          "Each strategy's start ⁰X, the first try (`start.from=default`, the rule in docs/soccer-world.md), beside the "
          "tuned start (`start.from=tuned`, the hand-tuned dive ⁰X was before the first try), the reference kick on the "
          "tuned walk and control (`start.from=reference`) and the best point known for the strategy "
          f"(`start.from=best_S1` …, experiments/search_best.py), on the same {args.fresh} fresh seeds (10000…):", "",
          "| strategy | start | F | f_WG | f_BC | f_BK | goals | head strikes |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in starts["default"]:
        for st in (st for st in STARTS if st in starts):
            r = starts[st][s]
            L.append(f"| {s} | {st} | {r['F']:.3f} ± {r['sd']:.3f} | {r['f_WG']:.3f} | {r['f_BC']:.3f} | {r['f_BK']:.3f} | "
                     f"{r['goals']}/{r['n']} | {r['head']:.0%} |")
    L += ["", f"## Learning gains over the start ({preset['title']})", "",
          f"Each run's strategy result is its best point re-evaluated on {args.final_repeats} fresh seeds "
          "(`final.repeats`); the start is evaluated on the same seeds (paired). Gain = F_learned / F_start − 1; "
          "goals = learned vs start on those seeds, summed over runs.", "",
          "| algorithm | strategy | runs | median gain | gains | goals learned | goals start |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for a in algs:
        for s, g in gains[a].items():
            if not g:
                continue
            gl = goals[a][s]
            L.append(f"| {ALG_LABEL.get(a, a)} | {s} | {len(g)} | {statistics.median(g):+.1%} | "
                     f"{', '.join(f'{x:+.0%}' for x in g)} | {sum(x[0] for x in gl)}/{sum(x[2] for x in gl)} | "
                     f"{sum(x[1] for x in gl)}/{sum(x[2] for x in gl)} |")
    allg = [x for a in algs if a == "pg" for g in gains[a].values() for x in g]
    if allg:
        L += ["", f"PG, all strategies and runs: median gain **{statistics.median(allg):+.1%}** (target ≥ +25 %)."]
    L += ["", "Final fresh-seed fitness, mean over runs:", "", "| algorithm | " + " | ".join(mean_final[algs[0]]) + " |",
          "| --- |" + " --- |" * len(mean_final[algs[0]])]
    for a in algs:
        L.append(f"| {ALG_LABEL.get(a, a)} | " + " | ".join(fmt(v) for v in mean_final[a].values()) + " |")
    L += [""] + against_start(runs, algs, list(mean_final[algs[0]]))
    L += crn_section(runs, list(crn_runs), list(mean_final[algs[0]]))
    walls = {a: [r["wall_time"] for _, r in runs[a]] for a in algs}
    L += ["", "Wall time per run: " + "; ".join(f"{ALG_LABEL.get(a, a)} {np.mean(w) / 60:.1f} min (mean of {len(w)})"
                                                for a, w in walls.items() if w) + ".", ""]
    L += ["## Fig. 3 analog: PG over three layers", "", f"![Fig. 3]({fig}/fig3_pg_three_layers.png)", "",
          "Center fitness of each strategy's sessions (" + ("every layer scores the whole chain's F" if whole else
                                                             "layer 1: f_WG, layer 2: + f_BC, layer 3: F")
          + "), mean and 95 % band.", "",
          "## Fig. 4 analog: PG-RC against PG at layer 3", "", f"![Fig. 4]({fig}/fig4_layer3.png)", ""]
    L += ["## Fig. 5 analog: the kick during layer-3 learning", ""]
    for s, f in films.items():
        if not f:
            continue
        L += [f"**{s}** (rows: four layer-3 center evaluations; columns: the kick from start to end; "
              f"[GIF]({fig}/{f['gif']})):", "", f"![Fig. 5 {s}]({fig}/{f['strip']})", "",
              "| evaluation | iteration | F recorded (experiment 1) | F replayed | goal | ball travel m |", "| --- | --- | --- | --- | --- | --- |"]
        for p in f["picks"]:
            L.append(f"| {p['index']} | {p['iteration']} | {p['recorded']:.3f} | {p['replayed']:.3f} | {p['goal']} | {fmt(p['travel'], 2)} |")
        L.append("")
    L += ["## Fig. 6 analog: gradient and relevance", "", f"![Fig. 6]({fig}/fig6_relevance.png)", "",
          "Frozen at layer-3 iteration: " + (", ".join(f"{k} {v if v is not None else 'never'}" for k, v in fig6.items()) or "–"), "",
          "## Fig. 7 analog: the shifted world", "", f"![Fig. 7]({fig}/fig7_shifted.png)", "",
          f"`scenario=attack_left_shifted` (plugins/soccer/shifted.py), S4, layer 3 only, {round(5 * args.budget_factor / 10 * 24)} "
          f"evaluations of 2 experiments (the paper's 120 at budget.factor 10), from the nominal {ALG_LABEL.get(args.shifted_from, args.shifted_from)} run's S4 result "
          f"(`start.from=RUN_DIR:S4`, run i of the shifted study from nominal run i), {len(shifted_seeds)} seed(s).", ""]
    for a, rs in shifted.items():
        if rs:
            start_f = [first_center(d, "S4") for d, _ in rs]
            L.append(f"- {ALG_LABEL.get(a, a)}: S4 {np.mean(start_f):.3f} at the start (its first center, 2 experiments) → "
                     f"{np.mean([r['strategies']['S4']['fitness'] for _, r in rs]):.3f} on {args.final_repeats} fresh seeds; "
                     f"parameters kept {np.mean([24 - len(layer3_frozen(r, 'S4')) for _, r in rs]):.1f} of 24")
    L += ["", "## The paper's claims", "", "| claim | paper | ours | verdict |", "| --- | --- | --- | --- |"]
    for c in claims:
        L.append("| " + " | ".join(c) + " |")
    L += ["", f"θ_BK,3 = kick.k1_tilt2, θ_BK,13 = kick.k2_fr_j1, θ_BK,24 = kick.unused (the added parameter no "
          "behavior reads). Runs: " + ", ".join(sorted({str(d.parent) for a in algs for d, _ in runs[a]})) + "."]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    main()
