"""Wall time of a whole ``pgrc`` run, before and after a change, back to back on the same machine.

    python experiments/bench_protocol.py --before /path/to/old/venv/bin/pgrc --after pgrc
    python experiments/bench_protocol.py --before OLD --after NEW --repeats 2 experiment=paper
    python experiments/bench_protocol.py --tiny --before pgrc --after pgrc     # smoke test
    python experiments/bench_protocol.py --before pgrc --after pgrc --after-extra common_random_numbers=true

Each of ``--before`` and ``--after`` is a ``pgrc`` executable (e.g. two venvs, one per checkout).
Both run the same overrides (default: the paper's protocol with 2 workers and Rerun off,
``experiment=paper evaluator=process evaluator.workers=2 rerun=off``), alternately, ``--repeats``
times each; the script prints each run's process wall time, its CPU time (all its processes,
workers included: on a loaded machine, CPU s / cores is the better estimate of the wall time on
idle cores), the learner's own ``wall_time`` (results.json), the experiments, the load average
before the run (other processes make every wall figure an upper bound) and the median speedups, and writes them to
``--out`` (default outputs/bench_protocol.json; ``--tiny``: none; experiments/results/ keeps the runs docs/reports/speed.md quotes).
"""

from __future__ import annotations

import argparse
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
    doc="Wall and CPU time of a whole pgrc run, before and after a change, back to back",
    smoke=["--tiny", "--before", "pgrc", "--after", "pgrc"], expect="speedup", out="--out",
    out_file="bench_protocol.json",
)

PAPER = ["experiment=paper", "evaluator=process", "evaluator.workers=2", "rerun=off"]
TINY = ["scenario=synthetic", "budget.factor=2", "final.repeats=1", "rerun=off"]
RESULTS = Path("outputs") / "bench_protocol.json"  # under the current directory: never a tracked file unless --out says so


def run_once(exe: str, overrides: list[str], run_dir: Path, env: dict[str, str]) -> dict:
    cmd = [exe, f"hydra.run.dir={run_dir}", "progress=false", *overrides]
    load = os.getloadavg()[0]
    done, wall, cpu = timed_run(cmd, env)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr[-3000:]}")
    results = json.loads((run_dir / "results.json").read_text())
    evaluations = results.get("evaluations", None)
    return {"wall_s": wall, "cpu_s": cpu, "learner_s": float(results.get("wall_time", float("nan"))), "load_before": load,
            "evaluations": evaluations, "experiments": results.get("experiments")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--before", required=True, help="the pgrc executable before the change")
    ap.add_argument("--after", required=True, help="the pgrc executable after the change")
    ap.add_argument("--repeats", type=int, default=1, help="runs of each (default 1)")
    ap.add_argument("--tiny", action="store_true", help="smoke test: a tiny demo budget")
    ap.add_argument("--before-extra", nargs="*", default=[], help="overrides added for the 'before' runs only")
    ap.add_argument("--after-extra", nargs="*", default=[], help="overrides added for the 'after' runs only")
    ap.add_argument("--out", type=Path, default=None, help=f"JSON output (default {RESULTS}; --tiny: none)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for both (default: the paper's protocol, 2 workers, rerun=off)")
    args = ap.parse_args()
    overrides = args.overrides or (TINY if args.tiny else PAPER)
    out_path = args.out if args.out is not None else (None if args.tiny else RESULTS)
    runs: dict[str, list[dict]] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory(prefix="pgrc-bench-protocol-") as tmp:
        env = dict(os.environ, XDG_CONFIG_HOME=f"{tmp}/config", XDG_DATA_HOME=f"{tmp}/data", MUJOCO_GL="egl")
        for i in range(args.repeats):
            order = ("before", "after") if i % 2 == 0 else ("after", "before")  # alternate against drift
            for which in order:
                exe = args.before if which == "before" else args.after
                extra = args.before_extra if which == "before" else args.after_extra
                r = run_once(exe, [*overrides, *extra], Path(tmp) / f"{which}-{i}", env)
                r["overrides"] = [*overrides, *extra]
                runs[which].append(r)
                print(f"{which:6s} run {i}: {r['wall_s']:7.1f} s wall, {r['cpu_s']:7.1f} CPU s (all processes), "
                      f"learner {r['learner_s']:7.1f} s, {r['experiments']} experiments, load before {r['load_before']:.2f}", flush=True)
    med = {k: statistics.median(r["wall_s"] for r in v) for k, v in runs.items()}
    cpu = {k: statistics.median(r["cpu_s"] for r in v) for k, v in runs.items()}
    extras = "".join(f"; {k} adds {' '.join(v)}" for k, v in (("before", args.before_extra), ("after", args.after_extra)) if v)
    print(f"pgrc {' '.join(overrides)}{extras}: median wall before {med['before']:.1f} s, after {med['after']:.1f} s, "
          f"speedup {med['before'] / med['after']:.2f}×; CPU s before {cpu['before']:.1f}, after {cpu['after']:.1f}, "
          f"ratio {cpu['before'] / cpu['after']:.2f}× ({os.cpu_count()} cores; CPU s / cores = the wall time on idle cores)")
    if out_path is not None:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        report = {"command": command_line("bench_protocol.py"), "overrides": overrides,
                  "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "cpus": os.cpu_count(), "runs": runs,
                  "median_wall_s": med, "median_cpu_s": cpu, "speedup": med["before"] / med["after"],
                  "cpu_ratio": cpu["before"] / cpu["after"]}
        out_path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"figures written to {out_path}")


if __name__ == "__main__":
    main()
