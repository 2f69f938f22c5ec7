"""Evaluators side by side on the soccer world: experiments/s and overhead per experiment.

    python experiments/bench_evaluators.py [--experiments 120] [--rounds 3]   (needs the [ray] extra)
    python experiments/bench_evaluators.py --tiny                            (a smoke test: seconds)
    python experiments/bench_evaluators.py --faults                          (kill -9 and node loss)
    python experiments/bench_evaluators.py --launchers                       (Hydra launchers × evaluators)

In one run, on the same batch of full attack_left experiments (strategy S1, the start parameters,
one seed per experiment), for:

1. ``serial``;
2. ``process`` with 2 workers;
3. ``ray`` with 2 actors on a private local instance of 2 CPUs;
4. ``ray`` with 2 actors on a local 2-node cluster (``ray.cluster_utils.Cluster``, 1 CPU each).

For each: the start-up time (building the evaluator and a first batch of one experiment per
worker, which builds the worlds), experiments/s over ``--rounds`` timed batches (median), and the
overhead per experiment: wall time × workers − the time spent inside experiments, per experiment.
The evaluators take turns batch by batch (1–3 together, then 4 with a fresh process pool, whose
rate is the "× process" reference of 4), so that the load of a shared machine hits them alike.
Outcomes are checked identical to serial's.

``--launchers`` runs, instead, a 2-job synthetic sweep (``pgrc -m algorithm=pg,pgrc
scenario=synthetic ...``) for every Hydra launcher (basic, joblib, submitit_local, ray) × evaluator
(serial, process ×2, ray ×2) and prints each cell's wall time, or the one line it refused with.

``--faults`` also kills one process worker and one Ray actor (SIGKILL) in the middle of a batch,
and removes the second node of the 2-node cluster in the middle of a batch, and prints how many
experiments were retried and whether the outcomes are still those of serial.
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import threading
import time

from pgrc.evaluation.evaluators import ProcessEvaluator, SerialEvaluator
from pgrc.evaluation.experiment import Job, RunnerSpec
from pgrc.params import ParameterSpace
from pgrc.plugins import load_registry
from pgrc.presets import strategies

from pgrc.commands.bench import Study

STUDY = Study(
    doc="Evaluators side by side on the soccer world: experiments/s and overhead per experiment",
    smoke=["--tiny", "--no-ray"], expect="| serial",
)

WEIGHTS = {"approach": 1.0, "control": 1.0, "kick": 1.0}


def soccer_jobs(n: int, seed0: int = 0) -> list[Job]:
    reg = load_registry()
    chain = tuple(strategies("paper")["S1"])
    groups = []
    for b in chain:
        for g in reg.behavior(b, "soccer").groups:
            if g not in groups:
                groups.append(g)
    space = ParameterSpace.from_groups([reg.group(g, "soccer") for g in groups], 0.1)
    params = space.as_dict(space.init_unit())
    return [Job(chain, params, WEIGHTS, seed0 + i) for i in range(n)]


def key(outs) -> list[tuple]:
    return [(o.seed, o.fitness, o.status, o.error) for o in outs]


def start(name: str, make, jobs: list[Job]) -> dict:
    """Build the evaluator and run one experiment per worker (every worker builds its world)."""
    t0 = time.perf_counter()
    ev = make()
    workers = getattr(ev, "workers", 1)
    ev.run(jobs[:workers])
    return {"name": name, "ev": ev, "workers": workers, "startup": time.perf_counter() - t0, "rates": [],
            "overheads": [], "outs": None}


def interleaved(rows: list[dict], jobs: list[Job], rounds: int) -> None:
    """Time ``rounds`` batches per evaluator, taking turns, so that a change of the machine's load
    (other users of the cores) hits them alike; close them all."""
    try:
        for _ in range(rounds):
            for r in rows:
                t = time.perf_counter()
                outs = r["ev"].run(jobs)
                wall = time.perf_counter() - t
                r["rates"].append(len(jobs) / wall)
                r["overheads"].append((wall * r["workers"] - sum(o.wall_time for o in outs)) / len(jobs))
                r["same"] = r.get("same", True) and (r["outs"] is None or key(outs) == key(r["outs"]))
                r["outs"] = outs
    finally:
        for r in rows:
            r["ev"].close()
    for r in rows:
        r["rate"], r["overhead"] = statistics.median(r["rates"]), statistics.median(r["overheads"])


def ray_cluster(nodes: int):
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    for _ in range(nodes - 1):
        cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    return cluster


def with_cluster(fn):
    import ray

    cluster = ray_cluster(2)
    ray.init(address=cluster.address, include_dashboard=False, logging_level="WARNING")
    try:
        return fn(cluster)
    finally:
        ray.shutdown()
        cluster.shutdown()


def kill_mid_batch(ev, jobs, pid_of) -> tuple[list, int]:
    """Run ``jobs``; once a few are done and both workers are up, SIGKILL one worker."""
    killed = []

    def killer():
        while ev.batch is None or len(ev.batch.queue) > len(jobs) - 4 or len(ev.pids) < 2:
            time.sleep(0.005)
        pid = pid_of(ev.pids[0])
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    threading.Thread(target=killer, daemon=True).start()
    outs = ev.run(jobs)
    return outs, len(killed)


def faults(jobs: list[Job], reference) -> None:
    from pgrc.evaluation.ray_evaluator import RayEvaluator

    spec = RunnerSpec("attack_left", {})
    print("\nfaults (the same batch):")
    ev = ProcessEvaluator(spec, workers=2)
    try:
        outs, killed = kill_mid_batch(ev, jobs, lambda pid: pid)
    finally:
        ev.close()
    print(f"  process ×2, kill -9 of one worker mid-batch: killed {killed}, retried "
          f"{sum(o.retries for o in outs)} experiment(s), outcomes identical to serial: {key(outs) == reference}")
    ev = RayEvaluator(spec, workers=2, num_cpus=2)
    try:
        outs, killed = kill_mid_batch(ev, jobs, lambda p: p[0])
    finally:
        ev.close()
    print(f"  ray ×2, kill -9 of one actor mid-batch: killed {killed}, retried "
          f"{sum(o.retries for o in outs)} experiment(s), outcomes identical to serial: {key(outs) == reference}")

    def node_loss(cluster):
        ev = RayEvaluator(spec, workers=2)
        try:
            ev.run(jobs[:2])
            removed = []

            def remover():
                while ev.batch is None or len(ev.batch.queue) > len(jobs) - 4:
                    time.sleep(0.005)
                node = cluster.list_all_nodes()[1]
                cluster.remove_node(node)
                removed.append(time.perf_counter())

            threading.Thread(target=remover, daemon=True).start()
            t = time.perf_counter()
            outs = ev.run(jobs)
            wall = time.perf_counter() - t
        finally:
            ev.close()
        print(f"  ray on a 2-node cluster, second node removed mid-batch: batch took {wall:.1f} s, retried "
              f"{sum(o.retries for o in outs)} experiment(s), Ray deaths seen {ev.stats['deaths']}, "
              f"outcomes identical to serial: {key(outs) == reference}")

    with_cluster(node_loss)


LAUNCHERS = ["basic", "joblib", "submitit_local", "ray"]
EVALUATORS = {"serial": ["evaluator=serial"], "process": ["evaluator=process", "evaluator.workers=2"],
              "ray": ["evaluator=ray", "evaluator.workers=2", "evaluator.num_cpus=2"]}


def launcher_table(tiny: bool, launchers: list[str]) -> None:
    import json
    import shutil
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    pgrc = str(Path(sys.executable).parent / "pgrc")
    if not Path(pgrc).exists():
        pgrc = shutil.which("pgrc") or "pgrc"
    sweep = ["-m", "algorithm=pg,pgrc", "scenario=synthetic", "rerun=off", "progress=false",
             "budget.factor=2", f"final.repeats={1 if tiny else 5}"]
    print("\n2-job synthetic sweep: pgrc " + " ".join(sweep) + " hydra/launcher=L <evaluator>")
    print("\n| launcher \\ evaluator | " + " | ".join(EVALUATORS) + " |")
    print("| --- |" + " --- |" * len(EVALUATORS))
    for launcher in launchers[:2] if tiny else launchers:
        cells = []
        for ev, ev_args in EVALUATORS.items():
            if tiny and ev == "ray":
                continue
            with tempfile.TemporaryDirectory() as tmp:
                args = [pgrc] + sweep + ev_args + [f"hydra.sweep.dir={tmp}/mr"]
                if launcher != "basic":
                    args.append(f"hydra/launcher={launcher}")
                t = time.perf_counter()
                proc = subprocess.run(args, cwd=tmp, capture_output=True, text=True, timeout=1800)
                wall = time.perf_counter() - t
                results = [json.loads(p.read_text()) for p in Path(tmp, "mr").glob("*/results.json")]
                if proc.returncode == 0 and len(results) == 2 and all(r["status"] == "ok" for r in results):
                    cells.append(f"works, {wall:.0f} s")
                else:
                    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
                    said = next((ln[ln.index("pgrc: error:"):] for ln in lines if "pgrc: error:" in ln),
                                lines[-1] if lines else "")
                    cells.append(f"fails (exit {proc.returncode}): {said.strip()[:200]}")
        print(f"| {launcher} | " + " | ".join(cells) + " |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--experiments", type=int, default=120, help="experiments per timed batch")
    ap.add_argument("--rounds", type=int, default=3, help="timed batches per evaluator (median)")
    ap.add_argument("--tiny", action="store_true", help="4 experiments, 1 round: a smoke test")
    ap.add_argument("--faults", action="store_true", help="also kill a worker and remove a node mid-batch")
    ap.add_argument("--no-ray", action="store_true", help="serial and process only")
    ap.add_argument("--launchers", nargs="?", const=",".join(LAUNCHERS), default=None,
                    help=f"the Hydra launcher × evaluator table instead (default: {','.join(LAUNCHERS)})")
    args = ap.parse_args()
    if args.launchers:
        launcher_table(args.tiny, args.launchers.split(","))
        return
    n, rounds = (4, 1) if args.tiny else (args.experiments, args.rounds)
    jobs = soccer_jobs(n)
    spec = RunnerSpec("attack_left", {})
    print(f"{n} attack_left experiments (S1, start parameters) per batch, {rounds} timed batch(es) each; "
          f"{os.cpu_count()} cores (shared: figures are upper bounds of the overheads)")
    # phase 1: serial, process and Ray on a private local instance, taking turns
    rows = [start("serial", lambda: SerialEvaluator(spec), jobs),
            start("process ×2", lambda: ProcessEvaluator(spec, workers=2), jobs)]
    if not args.no_ray:
        from pgrc.evaluation.ray_evaluator import RayEvaluator

        rows.append(start("ray ×2 (local, 2 CPUs)", lambda: RayEvaluator(spec, workers=2, num_cpus=2), jobs))
    interleaved(rows, jobs, rounds)
    reference = key(rows[0]["outs"])
    for r in rows:
        r["same"] = r["same"] and key(r["outs"]) == reference
        r["vs_process"] = r["rate"] / rows[1]["rate"]
    if not args.no_ray:
        # phase 2: Ray on a local 2-node cluster, taking turns with a fresh process pool
        def phase2(cluster):
            pair = [start("process ×2 (again)", lambda: ProcessEvaluator(spec, workers=2), jobs),
                    start("ray ×2 (2-node Cluster)", lambda: RayEvaluator(spec, workers=2), jobs)]
            interleaved(pair, jobs, rounds)
            return pair

        pair = with_cluster(phase2)
        for r in pair:
            r["same"] = r["same"] and key(r["outs"]) == reference
            r["vs_process"] = r["rate"] / pair[0]["rate"]
        rows += pair
    serial = rows[0]["rate"]
    print(f"\n| evaluator | workers | start-up s | experiments/s | × serial | × process | overhead ms/experiment "
          f"| outcomes = serial |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['name']} | {r['workers']} | {r['startup']:.1f} | {r['rate']:.1f} | {r['rate'] / serial:.2f} | "
              f"{r['vs_process']:.2f} | {1000 * r['overhead']:.1f} | {r['same']} |")
    if args.faults and not args.no_ray:
        faults(soccer_jobs(max(n, 12), seed0=1000), key(SerialEvaluator(spec).run(soccer_jobs(max(n, 12), 1000))))


if __name__ == "__main__":
    main()
