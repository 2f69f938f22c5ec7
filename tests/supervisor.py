"""A scripted supervisor for manual runs: answers every pending experiment through pgrc-tell.

The "robot" is the run's own world: each pending experiment (chain, raw parameters, seed) is run
with the world's scenario and its fitness terms are told back, so a manual run answered this way
must give the results of the same run with ``evaluator=serial``.

pgrc-ask and pgrc-tell are called through their entry points (``pgrc.commands.manual.ask_main``,
``tell_main``) in this process, or as the installed console scripts with ``--subprocess``.

    python tests/supervisor.py RUN_DIR [--max N] [--subprocess]     (ends when the run has finished)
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


def finished(d: Path) -> bool:
    """The run wrote its final results (not an interrupted part)."""
    try:
        return json.loads((d / "results.json").read_text())["status"] in ("ok", "stopped")
    except (OSError, ValueError, KeyError):
        return False


def call(name: str, argv: list[str], as_subprocess: bool) -> tuple[int, str]:
    """(exit code, stdout) of pgrc-ask / pgrc-tell."""
    if as_subprocess:
        r = subprocess.run([script(name), *argv], capture_output=True, text=True)
        return r.returncode, r.stdout + r.stderr * (r.returncode != 0)
    import contextlib
    import io

    from pgrc.commands.manual import ask_main, tell_main

    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            (ask_main if name == "pgrc-ask" else tell_main)(argv)
    except SystemExit as exc:
        return int(exc.code or 0), out.getvalue()
    return 0, out.getvalue()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--max", type=int, default=10**9, help="answer at most this many, then exit")
    ap.add_argument("--timeout", type=float, default=120.0, help="give up after this many seconds without work")
    ap.add_argument("--subprocess", action="store_true", help="call the pgrc-ask / pgrc-tell console scripts")
    args = ap.parse_args(argv)
    from pgrc.evaluation.experiment import ExperimentRunner, Job, RunnerSpec

    d = Path(args.run_dir)
    runner = None
    told, idle_since = 0, time.monotonic()
    while told < args.max:
        if finished(d):
            break
        if not (d / "run.json").exists() or not (d / "pending.json").exists():
            time.sleep(0.1)
            if time.monotonic() - idle_since > args.timeout:
                return 1
            continue
        pending = json.loads(call("pgrc-ask", [str(d), "--unanswered"], args.subprocess)[1] or "[]")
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
            code, out = call("pgrc-tell", [str(d), str(e["id"]), *words], args.subprocess)
            if code != 0:
                print(out, file=sys.stderr)
                return 2
            told += 1
            idle_since = time.monotonic()
    print(f"supervisor: told {told}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
