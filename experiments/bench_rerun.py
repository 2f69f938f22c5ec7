"""What Rerun logging costs: the demo's run time with ``rerun=off`` against ``rerun=save``.

Runs ``pgrc`` (the demo, plus any overrides you pass) alternately with Rerun off and saving,
``--repeats`` times each, and prints the median run time of each (the learner's own
``wall_time`` from results.json, and the whole process), the overhead of logging, the size of
``pgrc.rrd`` and that size per 1,000 evaluations; also the CPU time of all of each run's processes
(workers and the Rerun server included), the figure to trust on a loaded machine, split into the
learner's process (where the sink runs and Rerun's threads encode and write the recording) and
its workers (where the experiments run, and record their frames when a sink asks for them); the
split's overheads are shares of all the CPU of ``rerun=off``. It also checks that learning is the
same in every run (a digest of ``evaluations.jsonl`` and the best). Target
(docs/reports/speed.md): logging adds at most 5 % at ``rerun.rollouts=centers``. ``--out`` writes the
figures as JSON.

    python experiments/bench_rerun.py                              # the default demo
    python experiments/bench_rerun.py --repeats 5 scenario=attack_left rerun.rollouts=centers
    python experiments/bench_rerun.py --repeats 1 scenario=synthetic   # smoke test (seconds)
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
from _common import command_line, timed_run  # noqa: E402

STUDY = Study(
    doc="What Rerun logging costs: a run's time with rerun=off against rerun=save",
    smoke=["--repeats", "1", "scenario=synthetic", "budget.factor=2", "final.repeats=1"], expect="overhead",
    out="--out", out_file="bench_rerun.json",
)


#: ``pgrc`` in a Python that writes its own CPU time and its reaped children's (the workers) at exit
PGRC = """\
import atexit, json, os, resource, sys
def _cpu():
    own, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    with open(os.environ["PGRC_BENCH_CPU"], "w") as f:
        json.dump({"learner": own.ru_utime + own.ru_stime, "workers": kids.ru_utime + kids.ru_stime}, f)
atexit.register(_cpu)
from pgrc.commands.run import main
sys.argv = ["pgrc", *sys.argv[1:]]
sys.exit(main())
"""


def run_once(mode: str, run_dir: Path, overrides: list[str], env: dict[str, str]) -> dict[str, float]:
    cpu_file = run_dir.parent / f"{run_dir.name}.cpu.json"
    env = dict(env, PGRC_BENCH_CPU=str(cpu_file))
    cmd = [sys.executable, "-P", "-c", PGRC, f"rerun={mode}", f"hydra.run.dir={run_dir}", "progress=false", *overrides]
    done, process, cpu = timed_run(cmd, env)
    if done.returncode != 0:
        sys.exit(f"pgrc {' '.join(cmd[3:])} failed:\n{done.stderr[-2000:]}")
    results = json.loads((run_dir / "results.json").read_text())
    journal = [json.loads(line) for line in (run_dir / "evaluations.jsonl").read_text().splitlines() if line.strip()]
    learned = hashlib.sha256(json.dumps([[r.get("index"), r.get("role"), r.get("params"), r.get("fitness")] for r in journal]
                                        + [results.get("best")], sort_keys=True).encode()).hexdigest()[:16]
    rrd = run_dir / "pgrc.rrd"
    split = json.loads(cpu_file.read_text())
    return {"learner": float(results["wall_time"]), "process": process, "cpu": cpu,
            "cpu_learner": split["learner"], "cpu_workers": split["workers"],
            "rrd_mb": rrd.stat().st_size / 1e6 if rrd.exists() else 0.0,
            "evaluations": float(results.get("evaluations", 0)), "experiments": float(results.get("experiments", 0)),
            "learning": learned}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="runs per mode (default 3)")
    parser.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for both modes")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    print(f"load average before: {load_before:.2f}", flush=True)
    with tempfile.TemporaryDirectory(prefix="pgrc-bench-rerun-") as tmp:
        env = dict(os.environ, XDG_CONFIG_HOME=f"{tmp}/config", XDG_DATA_HOME=f"{tmp}/data")
        runs: dict[str, list[dict[str, float]]] = {"off": [], "save": []}
        for i in range(args.repeats):
            for mode in ("off", "save") if i % 2 == 0 else ("save", "off"):  # alternate against drift
                runs[mode].append(run_once(mode, Path(tmp) / f"{mode}-{i}", args.overrides, env))
    med = {m: {k: statistics.median(r[k] for r in rs) for k in rs[0] if k != "learning"} for m, rs in runs.items()}
    digests = {r["learning"] for rs in runs.values() for r in rs}
    print(f"pgrc {' '.join(args.overrides) or '(demo)'}: median of {args.repeats} runs per mode "
          f"(load average after: {os.getloadavg()[0]:.2f}); the learner/workers rows' overhead is a share of all CPU")
    print(f"{'':10}{'rerun=off':>12}{'rerun=save':>12}{'overhead':>10}")
    for key, label in (("learner", "learner s"), ("process", "process s"), ("cpu", "CPU s"),
                       ("cpu_learner", "  learner"), ("cpu_workers", "  workers")):
        off, save = med["off"][key], med["save"][key]
        base = med["off"]["cpu"] if key.startswith("cpu_") else off  # the split: shares of all CPU
        print(f"{label:10}{off:12.2f}{save:12.2f}{100 * (save - off) / base:9.1f}%")
    evals = med["save"]["evaluations"]
    per_1000 = 1000 * med["save"]["rrd_mb"] / evals if evals else float("nan")
    print(f"pgrc.rrd  {med['save']['rrd_mb']:.2f} MB for {evals:.0f} evaluations ({med['save']['experiments']:.0f} experiments): "
          f"{per_1000:.2f} MB per 1000 evaluations")
    if len(digests) == 1:
        print("learning (evaluations.jsonl, the best): identical in every run")
    else:
        each = ", ".join(f"{m} {r['learning']}" for m, rs in runs.items() for r in rs)
        print(f"learning (evaluations.jsonl, the best): DIFFERS between runs ({each})")
    if args.out is not None:
        report = {"command": command_line("bench_rerun.py"), "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                  "load_before": load_before, "load_after": os.getloadavg()[0], "runs": runs, "median": med,
                  "overhead_learner": (med["save"]["learner"] - med["off"]["learner"]) / med["off"]["learner"],
                  "overhead_process": (med["save"]["process"] - med["off"]["process"]) / med["off"]["process"],
                  "overhead_cpu": (med["save"]["cpu"] - med["off"]["cpu"]) / med["off"]["cpu"],
                  "rrd_mb_per_1000_evaluations": per_1000,
                  "learning_identical": len(digests) == 1}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")
        print(f"figures written to {args.out}")


if __name__ == "__main__":
    main()
