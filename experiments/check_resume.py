"""Kill -9 a pgrc run at random points, resume each with pgrc-resume, compare with an uninterrupted run.

    python experiments/check_resume.py                                   # 10 points, paper protocol, synthetic
    python experiments/check_resume.py --points 3 --args "experiment=paper scenario=attack_left seed=5 \\
        rerun=off evaluator=process evaluator.workers=2 budget.factor=2"
    python experiments/check_resume.py --tiny                            # smoke test: 2 points, seconds
    python experiments/check_resume.py --multirun --points 1 --args "experiment=paper scenario=synthetic \
        rerun=off seed=1,2 hydra/launcher=joblib"                         # a kill inside a (joblib) multirun

For every point: the run is started in a fresh directory, killed with SIGKILL (its whole process
group, workers included) once its journal holds k records (k drawn uniformly over the reference
run's journal, k = N meaning "during the final re-evaluation"), then ``pgrc-resume`` continues it.
Printed per point: k asked, records and bytes of a torn last line found in the journal at the kill,
the resume's wall time, whether results.json equals the reference apart from wall times and
provenance, and whether both journals are equal record for record (apart from wall times).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pgrc.commands.bench import Study, shared

shared(__file__)  # experiments/_common.py, importable by name
from _common import scrub  # noqa: E402

STUDY = Study(
    doc="Kill -9 a pgrc run at random points, resume each with pgrc-resume, compare with an uninterrupted run",
    smoke=["--tiny", "--points", "1"], expect="resumed runs identical", out="--out",
)


def journal(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(l) for l in path.read_text(encoding="utf-8").splitlines() if l.strip()]


def lines(path: Path) -> int:
    try:
        with open(path, "rb") as f:
            return f.read().count(b"\n")
    except FileNotFoundError:
        return 0


def script(name: str) -> str:
    beside = Path(sys.executable).parent / name
    return str(beside) if beside.exists() else name


MULTIRUN = False


def pgrc(args: list[str], run_dir: Path, **kw) -> subprocess.Popen:
    first, where = (["-m"], [f"hydra.sweep.dir={run_dir}"]) if MULTIRUN else ([], [f"hydra.run.dir={run_dir}"])
    return subprocess.Popen([script("pgrc"), *first, *args, *where, "progress=false"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


def jobs(run: Path) -> list[Path]:
    """The run directories: ``run`` itself, or the jobs of a multirun."""
    return sorted(p.parent.relative_to(run) for p in run.glob("*/run.json")) if MULTIRUN else [Path(".")]


def journal_lines(run: Path) -> int:
    if MULTIRUN:
        return sum(lines(p) for p in run.glob("*/evaluations.jsonl"))
    return lines(run / "evaluations.jsonl")


def compare_all(ref: Path, run: Path) -> tuple[bool, bool, str]:
    names = jobs(ref)
    if jobs(run) != names:
        return False, False, f"jobs {jobs(run)} vs {names}"
    out = [compare(ref / n, run / n) for n in names]
    return all(o[0] for o in out), all(o[1] for o in out), "; ".join(o[2] for o in out if o[2])


def compare(ref: Path, run: Path) -> tuple[bool, bool, str]:
    why = []
    try:
        a, b = json.loads((ref / "results.json").read_text()), json.loads((run / "results.json").read_text())
        same_results = scrub(a) == scrub(b)
        if not same_results:
            why.append("results differ")
        if "provenance" not in b:
            why.append("no provenance")
    except FileNotFoundError:
        same_results = False
        why.append("no results.json")
    same_journal = True
    for name in ("evaluations.jsonl", "iterations.jsonl"):
        ja, jb = journal(ref / name), journal(run / name)
        if scrub(ja) != scrub(jb):
            same_journal = False
            n = next((i for i, (x, y) in enumerate(zip(ja, jb)) if scrub(x) != scrub(y)), min(len(ja), len(jb)))
            why.append(f"{name}: {len(jb)} records vs {len(ja)}, first difference at {n}")
    return same_results, same_journal, "; ".join(why)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--args", default="experiment=paper scenario=synthetic seed=5 rerun=off",
                    help="the pgrc overrides of the run (quoted)")
    ap.add_argument("--points", type=int, default=10, help="kill points")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill points")
    ap.add_argument("--out", default=None, help="keep the run directories here (default: a temporary directory)")
    ap.add_argument("--tiny", action="store_true", help="smoke test: 2 points of a tiny synthetic run")
    ap.add_argument("--multirun", action="store_true", help="the args are a multirun (pgrc -m): kill the sweep, "
                    "resume its directory, compare job by job")
    a = ap.parse_args(argv)
    global MULTIRUN
    MULTIRUN = a.multirun
    args = shlex.split(a.args)
    if a.tiny:
        args = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2",
                "seed=5"]
        a.points = min(a.points, 2)
    out = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="check_resume_"))
    out.mkdir(parents=True, exist_ok=True)
    rng = random.Random(a.seed)

    ref = out / "reference"
    shutil.rmtree(ref, ignore_errors=True)
    t = time.perf_counter()
    p = pgrc(args, ref)
    _, err = p.communicate()
    ref_wall = time.perf_counter() - t
    if p.returncode != 0:
        print(f"reference run failed ({p.returncode}): {err.strip().splitlines()[-1:]}")
        return 1
    n = journal_lines(ref)
    print(f"pgrc {' '.join(args)}")
    print(f"reference: {n} evaluations in the journal, {ref_wall:.1f} s (wall, shared machine)")
    print(f"{'point':>5} {'k asked':>8} {'journal at kill':>16} {'torn bytes':>10} {'resume s':>9} "
          f"{'results':>8} {'journal':>8}  notes")
    ok = 0
    for i in range(a.points):
        k = rng.randint(1, n)
        run = out / f"point{i}"
        shutil.rmtree(run, ignore_errors=True)
        p = pgrc(args, run)
        while p.poll() is None and journal_lines(run) < k:
            time.sleep(0.002)
        finished = p.poll() is not None
        if not finished:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        held, torn = 0, 0
        for j in jobs(run):
            ev = run / j / "evaluations.jsonl"
            raw = ev.read_bytes() if ev.exists() else b""
            held += raw.count(b"\n")
            torn += len(raw) - (raw.rfind(b"\n") + 1)
        t = time.perf_counter()
        r = subprocess.run([script("pgrc-resume"), str(run), "progress=false"], capture_output=True, text=True)
        resume_wall = time.perf_counter() - t
        same_r, same_j, why = compare_all(ref, run)
        if r.returncode != 0:
            why = f"pgrc-resume exit {r.returncode}: {r.stderr.strip().splitlines()[-1:]} " + why
        if finished:
            why = "run finished before the kill " + why
        good = same_r and same_j and r.returncode == 0
        ok += good
        print(f"{i:>5} {k:>8} {held:>16} {torn:>10} {resume_wall:>9.1f} {str(same_r):>8} {str(same_j):>8}  {why}")
    print(f"{ok}/{a.points} resumed runs identical to the reference (results.json apart from wall times and "
          f"provenance; journals record for record apart from wall times); directories in {out}")
    return 0 if ok == a.points else 1


if __name__ == "__main__":
    raise SystemExit(main())
