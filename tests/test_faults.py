"""Faults of the machine: a disk that refuses a write, a main process killed under its workers.

A journal that cannot be written stops the run at once; pgrc-resume continues it identically. Two ways a disk refuses: a real full file system (a small tmpfs, mounted for the test: needs root,
else the test is skipped), and a file-size limit (``RLIMIT_FSIZE``: writes past it fail with
EFBIG), under which results.json still fits and must say ``failed`` with the reason.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import command

from pgrc.runs import records

pytestmark = pytest.mark.slow  # console scripts as subprocesses

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2", "progress=false"]
TIMEFUL = ("wall_time", "provenance", "started", "journal", "chain", "digest")  # times, and digests over them


def scrub(obj):
    return records.scrub(obj, TIMEFUL)


def journal(d: Path) -> list[dict]:
    return scrub([json.loads(line) for line in (d / "evaluations.jsonl").read_text().splitlines()])


def pgrc(args: list[str], cwd: Path, preexec=None, script: str = "pgrc") -> subprocess.CompletedProcess:
    return subprocess.run(command(script) + args, cwd=cwd, capture_output=True, text=True, timeout=300,
                          preexec_fn=preexec)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("ref") / "run"
    proc = pgrc(SMALL + [f"hydra.run.dir={d}"], d.parent)
    assert proc.returncode == 0, proc.stderr
    return d


def assert_stopped_in_one_line(proc: subprocess.CompletedProcess, errno_text: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "Logging error" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("pgrc: error: ")]
    assert len(errors) == 1 and errno_text in errors[0] and "pgrc-resume" in errors[0], proc.stderr


def assert_whole_lines(d: Path) -> None:
    from pgrc.runs.journal import read_chain

    for name in ("evaluations.jsonl", "iterations.jsonl"):
        raw = (d / name).read_bytes()
        assert raw.endswith(b"\n"), f"{name} ends with a torn line"
        read_chain(d / name)  # its digest chain is whole


def test_a_full_disk_stops_the_run_and_pgrc_resume_continues_it_identically(tmp_path, reference):
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here (needs root): {mounted.stderr.decode().strip()}")
    try:
        d = disk / "run"
        proc = pgrc(SMALL + [f"hydra.run.dir={d}"], tmp_path)
        assert_stopped_in_one_line(proc, "No space left on device")
        assert_whole_lines(d)
        if (d / "results.json").exists():  # where space allowed
            assert json.loads((d / "results.json").read_text())["status"] == "failed"
        assert subprocess.run(["mount", "-o", "remount,size=20m", str(disk)]).returncode == 0  # space is back
        resumed = pgrc([str(d)], tmp_path, script="pgrc-resume")
        assert resumed.returncode == 0, resumed.stderr
        assert scrub(json.loads((d / "results.json").read_text())) == scrub(
            json.loads((reference / "results.json").read_text()))
        assert journal(d) == journal(reference)
    finally:
        subprocess.run(["umount", "-l", str(disk)])


def test_a_journal_that_cannot_grow_leaves_a_failed_results_json_and_resumes_identically(tmp_path, reference):
    def limit_file_size() -> None:  # Python ignores SIGXFSZ: a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (120_000, 120_000))

    d = tmp_path / "run"
    proc = pgrc(SMALL + [f"hydra.run.dir={d}"], tmp_path, preexec=limit_file_size)
    assert_stopped_in_one_line(proc, "File too large")
    assert_whole_lines(d)
    results = json.loads((d / "results.json").read_text())
    assert results["status"] == "failed" and "File too large" in results["error"]
    assert results["journal"]["evaluations.jsonl"]["lines"] == len((d / "evaluations.jsonl").read_text().splitlines())
    resumed = pgrc([str(d)], tmp_path, script="pgrc-resume")
    assert resumed.returncode == 0, resumed.stderr
    assert scrub(json.loads((d / "results.json").read_text())) == scrub(json.loads((reference / "results.json").read_text()))
    assert journal(d) == journal(reference)
    assert not list(d.glob("*.tmp"))
    assert os.path.getsize(d / "learning_curves.png") > 0


def test_workers_exit_quietly_when_the_main_process_is_killed(tmp_path):
    """kill -9 of pgrc mid-run: its process-pool workers find their pipe broken and leave without
    a word (their stderr is pgrc's)."""
    d = tmp_path / "run"
    p = subprocess.Popen(command("pgrc") + SMALL + ["evaluator=process", "evaluator.workers=2", "budget.factor=20",
                                                    f"hydra.run.dir={d}"],
                         cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (d / "evaluations.jsonl").exists() or (d / "evaluations.jsonl").read_bytes().count(b"\n") < 20:
        assert p.poll() is None and time.monotonic() < deadline, p.stderr.read() if p.poll() is not None else ""
        time.sleep(0.02)
    os.kill(p.pid, signal.SIGKILL)  # the main process only: the workers see it go
    p.wait()
    err = p.stderr.read()  # EOF once every worker has exited too
    assert err.strip() == "", err
