"""One process at a time owns a run directory (pgrc.runs.runfiles: ``claim_fresh``, ``claim_existing``).

Two ``pgrc`` started into one directory at once, a ``pgrc-resume`` of a run that is still running, two
``pgrc-resume`` of one killed run: exactly one goes on, the other is refused in one line naming the
directory and the process that holds it (exit 2) and writes nothing. A run killed with SIGKILL leaves
its lock file, which does not block the resume (the lock is the kernel's). A run that waits for a
person's scores (``evaluator.ask=bridge``) stays alive without using the CPU: the live run of these
tests.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import PAPER, command

pytestmark = pytest.mark.slow  # real pgrc and pgrc-resume processes meeting in one directory

#: a run that stays alive: it waits (up to a minute) for the scores of its first experiments
WAITING = ["experiment=robot", "scenario=synthetic", "layers=[]", "evaluator.ask=bridge", "evaluator.wait_s=120",
           "progress=false"]
SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=1", "progress=false"]


def start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def wait_for(condition, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def holder(run: Path) -> int | None:
    try:
        return json.loads((run / "run.lock").read_text()).get("pid")
    except (OSError, ValueError):
        return None


def waiting(run: Path) -> bool:
    return (run / "pending.json").is_file()


def stop(p: subprocess.Popen, sig: int = signal.SIGKILL) -> None:
    if p.poll() is None:
        os.killpg(p.pid, sig)
    p.communicate(timeout=60)


def files(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}


def refused(proc: subprocess.CompletedProcess, run: Path, pid: int) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert f"run directory {run} is in use by pid {pid}" in lines[0], lines[0]
    return lines[0]


def test_of_two_pgrc_started_into_one_directory_exactly_one_goes_on(tmp_path):
    run = tmp_path / "run"
    a = start(command("pgrc") + WAITING + ["seed=1", f"hydra.run.dir={run}"], tmp_path)
    b = start(command("pgrc") + WAITING + ["seed=2", f"hydra.run.dir={run}"], tmp_path)
    try:
        wait_for(lambda: a.poll() is not None or b.poll() is not None, "one of them to be refused")
        loser, winner = (a, b) if a.poll() is not None else (b, a)
        err = loser.communicate(timeout=60)[1]
        assert loser.returncode == 2, err
        (line,) = err.strip().splitlines()
        assert f"run directory {run} is in use by pid {winner.pid}" in line
        wait_for(lambda: waiting(run), "the winner to ask for its scores")
        assert winner.poll() is None and holder(run) == winner.pid
        snapshot = json.loads((run / "run.json").read_text())
        assert snapshot["config"]["seed"] == (1 if winner is a else 2)  # the winner's run, not a mix
    finally:
        for p in (a, b):
            stop(p)


def test_a_resume_of_a_running_run_and_a_run_into_it_are_refused_and_a_kill_9_leaves_no_lock(tmp_path):
    run = tmp_path / "run"
    first = start(command("pgrc") + WAITING + [f"hydra.run.dir={run}"], tmp_path)
    try:
        wait_for(lambda: waiting(run), "the run to wait for its scores")
        before = files(run)
        resume = subprocess.run(command("pgrc-resume") + [str(run)], capture_output=True, text=True, timeout=120)
        line = refused(resume, run, first.pid)
        assert f"pgrc-resume {run}" in line  # the way on once it has stopped
        again = subprocess.run(command("pgrc") + WAITING + [f"hydra.run.dir={run}"], capture_output=True, text=True,
                               timeout=120, cwd=tmp_path)
        refused(again, run, first.pid)
        assert files(run) == before  # neither wrote anything
    finally:
        stop(first)  # kill -9: the lock file stays, the kernel's lock goes
    assert holder(run) == first.pid
    second = start(command("pgrc-resume") + [str(run), "progress=false"], tmp_path)
    try:
        wait_for(lambda: holder(run) == second.pid and waiting(run), "the resume to own the run")
        third = subprocess.run(command("pgrc-resume") + [str(run)], capture_output=True, text=True, timeout=120)
        refused(third, run, second.pid)
    finally:
        stop(second)


def test_of_two_resumes_of_one_killed_run_one_goes_on_and_the_journal_stays_one_chain(tmp_path):
    from pgrc.runs.journal import read_chain, verify_run

    run = tmp_path / "run"
    p = start(command("pgrc") + SMALL + ["budget.factor=6", f"hydra.run.dir={run}"], tmp_path)
    wait_for(lambda: (run / "evaluations.jsonl").is_file() and (run / "evaluations.jsonl").stat().st_size > 20000
             or p.poll() is not None, "some evaluations")
    stop(p)
    assert not (run / "results.json").exists(), "the run ended before the kill: give it a bigger budget"
    a = start(command("pgrc-resume") + [str(run), "progress=false"], tmp_path)
    b = start(command("pgrc-resume") + [str(run), "progress=false"], tmp_path)
    outs = [q.communicate(timeout=300)[1] for q in (a, b)]
    codes = sorted(q.returncode for q in (a, b))
    if codes == [0, 0]:  # the second started once the first had finished: it found the run finished
        assert any("finished already" in e for e in outs), outs
    else:
        assert codes == [0, 2], outs
        (line,) = [e for q, e in zip((a, b), outs) if q.returncode == 2][0].strip().splitlines()
        winner = a if a.returncode == 0 else b
        assert f"run directory {run} is in use by pid {winner.pid}" in line
    verify_run(run)  # results.json's digest, both journals one unbroken chain ending where it says
    records = read_chain(run / "evaluations.jsonl")[0]
    assert [r["index"] for r in records] == list(range(len(records)))
    assert json.loads((run / "results.json").read_text())["status"] == "ok"


@pytest.mark.parametrize("where", ["empty", "dangling link", "link to a directory"])
def test_a_run_directory_that_is_not_a_directory_of_its_own_is_refused_in_one_line(tmp_path, where, forked):
    """``pgrc`` forked from a process that imported it (tests/forked.py): a process of its own."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    if where == "empty":
        arg = "hydra.run.dir="
    else:
        target = tmp_path / ("nothing" if where == "dangling link" else "elsewhere")
        if where == "link to a directory":
            target.mkdir()
        os.symlink(target, tmp_path / "link")
        arg = f"hydra.run.dir={tmp_path / 'link'}"
    r = forked().run("pgrc", SMALL + [arg], cwd=cwd, timeout=120)
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("pgrc: error: hydra.run.dir=") and ("empty" in line or "symbolic link" in line), line
    assert list(cwd.iterdir()) == [] and not (tmp_path / "nothing").exists()
    if where == "link to a directory":
        assert list((tmp_path / "elsewhere").iterdir()) == []


def test_a_folder_holding_a_users_own_files_is_not_written_into(tmp_path, forked):
    folder = tmp_path / "mine"
    folder.mkdir()
    for name, text in (("best_params.yaml", "my: own\n"), ("learning_curves.png", "my picture")):
        (folder / name).write_text(text)
    before = files(folder)
    r = forked().run("pgrc", SMALL + [f"hydra.run.dir={folder}"], cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert f"run directory {folder} holds files of its own" in line and "best_params.yaml" in line
    assert files(folder) == before and sorted(p.name for p in folder.iterdir()) == sorted(before)


def test_the_python_api_claims_and_releases_its_directory(tmp_path):
    """``pgrc.api.run`` holds the lock while it runs and gives it up when it returns: a later
    resume in another process can take it."""
    from pgrc.api import run
    from pgrc.config import BudgetConfig, FinalConfig, RunConfig
    from pgrc.runs import runfiles
    from pgrc.runs.sinks import Sink

    d = tmp_path / "run"
    seen = []

    class Spy(Sink):
        def open(self, info):
            seen.append(runfiles.owns(d))

    run(RunConfig(strategies=PAPER, progress=False, budget=BudgetConfig(factor=2), final=FinalConfig(repeats=1)), d,
        extra_sinks=[Spy()])
    assert seen == [True] and not runfiles.owns(d)
    r = subprocess.run(command("pgrc-resume") + [str(d)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "finished already" in r.stderr, r.stderr
