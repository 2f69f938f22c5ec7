"""What Rerun logging costs: the demo's run time with ``rerun=off`` against ``rerun=save``.

Runs ``pgrc`` (the demo, plus any overrides you pass) alternately with Rerun off and saving,
``--repeats`` times each, and prints the median run time of each (the learner's own
``wall_time`` from results.json, and the whole process), the overhead of logging, the size of
``pgrc.rrd`` and that size per 1,000 evaluations; also the CPU time of all of each run's processes
(workers and the Rerun server included), the figure to trust on a loaded machine. Target (docs/speed.md): logging adds at most
5 % at ``rerun.rollouts=centers``. ``--out`` writes the figures as JSON.

    python experiments/bench_rerun.py                              # the default demo
    python experiments/bench_rerun.py --repeats 5 scenario=attack_left rerun.rollouts=centers
    python experiments/bench_rerun.py --repeats 1 scenario=synthetic   # smoke test (seconds)
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run_once(mode: str, run_dir: Path, overrides: list[str], env: dict[str, str]) -> dict[str, float]:
    cmd = ["pgrc", f"rerun={mode}", f"hydra.run.dir={run_dir}", "progress=false", *overrides]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    process = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr[-2000:]}")
    results = json.loads((run_dir / "results.json").read_text())
    rrd = run_dir / "pgrc.rrd"
    return {"learner": float(results["wall_time"]), "process": process, "cpu": cpu,
            "rrd_mb": rrd.stat().st_size / 1e6 if rrd.exists() else 0.0,
            "evaluations": float(results.get("evaluations", 0)), "experiments": float(results.get("experiments", 0))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="runs per mode (default 3)")
    parser.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for both modes")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="pgrc-bench-rerun-") as tmp:
        env = dict(os.environ, XDG_CONFIG_HOME=f"{tmp}/config", XDG_DATA_HOME=f"{tmp}/data")
        runs: dict[str, list[dict[str, float]]] = {"off": [], "save": []}
        for i in range(args.repeats):
            for mode in ("off", "save") if i % 2 == 0 else ("save", "off"):  # alternate against drift
                runs[mode].append(run_once(mode, Path(tmp) / f"{mode}-{i}", args.overrides, env))
    med = {m: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for m, rs in runs.items()}
    print(f"pgrc {' '.join(args.overrides) or '(demo)'}: median of {args.repeats} runs per mode")
    print(f"{'':10}{'rerun=off':>12}{'rerun=save':>12}{'overhead':>10}")
    for key, label in (("learner", "learner s"), ("process", "process s"), ("cpu", "CPU s")):
        off, save = med["off"][key], med["save"][key]
        print(f"{label:10}{off:12.2f}{save:12.2f}{100 * (save - off) / off:9.1f}%")
    evals = med["save"]["evaluations"]
    per_1000 = 1000 * med["save"]["rrd_mb"] / evals if evals else float("nan")
    print(f"pgrc.rrd  {med['save']['rrd_mb']:.2f} MB for {evals:.0f} evaluations ({med['save']['experiments']:.0f} experiments): "
          f"{per_1000:.2f} MB per 1000 evaluations")
    if args.out is not None:
        report = {"command": " ".join(["experiments/bench_rerun.py", *sys.argv[1:]]), "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                  "load_after": os.getloadavg()[0], "runs": runs, "median": med,
                  "overhead_learner": (med["save"]["learner"] - med["off"]["learner"]) / med["off"]["learner"],
                  "overhead_process": (med["save"]["process"] - med["off"]["process"]) / med["off"]["process"],
                  "overhead_cpu": (med["save"]["cpu"] - med["off"]["cpu"]) / med["off"]["cpu"],
                  "rrd_mb_per_1000_evaluations": per_1000}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")
        print(f"figures written to {args.out}")


if __name__ == "__main__":
    main()
