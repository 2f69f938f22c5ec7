"""A scripted supervisor for manual runs: answers every pending experiment through pgrc-tell.

The "robot" is the run's own world: each pending experiment (chain, raw parameters, seed) is run
with the world's scenario and its fitness terms are told back, so a manual run answered this way
must give the results of the same run with ``evaluator=serial``.

    python tests/supervisor.py RUN_DIR [--max N] [--measurements] [--until-done]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path


def script(name: str) -> str:
    beside = Path(sys.executable).parent / name
    return str(beside) if beside.exists() else name


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--max", type=int, default=10**9, help="answer at most this many, then exit")
    ap.add_argument("--timeout", type=float, default=120.0, help="give up after this many seconds without work")
    ap.add_argument("--stop-file", default=None, help="exit once this file exists")
    args = ap.parse_args(argv)
    from pgrc.experiment import ExperimentRunner, Job, RunnerSpec

    d = Path(args.run_dir)
    runner = None
    told, idle_since = 0, time.monotonic()
    while told < args.max:
        if args.stop_file and Path(args.stop_file).exists():
            break
        if not (d / "run.json").exists() or not (d / "pending.json").exists():
            time.sleep(0.1)
            if time.monotonic() - idle_since > args.timeout:
                return 1
            continue
        out = subprocess.run([script("pgrc-ask"), str(d), "--unanswered"], capture_output=True, text=True)
        pending = json.loads(out.stdout or "[]")
        if not pending:
            time.sleep(0.1)
            if time.monotonic() - idle_since > args.timeout:
                return 1
            continue
        if runner is None:
            cfg = json.loads((d / "run.json").read_text())["config"]
            runner = ExperimentRunner(RunnerSpec(cfg["scenario"]["name"], cfg["scenario"]["options"],
                                                 tuple(cfg["plugins"]), cfg["faults"]["failure_penalty"]))
        for e in pending[: args.max - told]:
            all_params = dict(e["params"])
            o = runner.run(Job(tuple(e["chain"]), all_params, e["terms"], e["seed"]))
            if o.status != "ok":
                words = ["--failed", o.error]
            else:
                words = [f"{k}={v!r}" for k, v in o.terms.items()]
            r = subprocess.run([script("pgrc-tell"), str(d), str(e["id"]), *words], capture_output=True, text=True)
            if r.returncode != 0:
                print(r.stderr, file=sys.stderr)
                return 2
            told += 1
            idle_since = time.monotonic()
    print(f"supervisor: told {told}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
