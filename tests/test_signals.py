"""SIGTERM, SIGINT and a double Ctrl-C on a real ``pgrc``; sinks that cannot deliver never hang a run.

Every stop leaves results.json with status "interrupted" and counts equal to the journal (or, after
a second Ctrl-C, a journal of whole lines), and the run resumes to the uninterrupted result.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import command

from pgrc.runs.records import scrub

pytestmark = pytest.mark.slow  # signals sent to pgrc subprocesses

# the paper's protocol at half its budget: ~770 evaluations, a signal after 200 stops it in the middle
PAPER_SYN = ["experiment=paper", "scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=5",
             "final.repeats=2", "progress=false"]
SOCCER = ["scenario=attack_left", "evaluator=process", "evaluator.workers=2", "rerun=off", "budget.factor=2",
          "final.repeats=1", "progress=false"]


def journal_lines(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def start(args: list[str], d: Path) -> subprocess.Popen:
    return subprocess.Popen(command("pgrc") + args + [f"hydra.run.dir={d}"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def wait_for(p: subprocess.Popen, d: Path, n: int, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while journal_lines(d / "evaluations.jsonl") < n:
        assert p.poll() is None, f"pgrc ended before {n} evaluations: {p.stderr.read()}"
        assert time.monotonic() < deadline
        time.sleep(0.01)


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def consistent(d: Path) -> dict:
    """results.json says interrupted and counts what the journal holds; every line is whole."""
    lines = (d / "evaluations.jsonl").read_bytes().splitlines(keepends=True)
    assert all(l.endswith(b"\n") for l in lines)
    records = [json.loads(l) for l in lines]
    assert [r["index"] for r in records] == list(range(len(records)))
    res = json.loads((d / "results.json").read_text())
    assert res["status"] == "interrupted"
    assert res["evaluations"] == len(records)
    assert res["experiments"] == sum(len(r["experiments"]) for r in records)
    return res


def resumes_to(d: Path, ref: Path) -> None:
    r = subprocess.run(command("pgrc-resume") + [str(d)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    a, b = json.loads((ref / "results.json").read_text()), json.loads((d / "results.json").read_text())
    assert scrub(a) == scrub(b)




@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref") / "run"
    p = start(PAPER_SYN, d)
    assert p.wait(timeout=300) == 0
    return d


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_writes_interrupted_results_and_the_plot_then_resumes(reference, tmp_path, sig, code):
    d = tmp_path / "run"
    p = start(PAPER_SYN, d)
    wait_for(p, d, 200)
    p.send_signal(sig)
    assert p.wait(timeout=30) == code
    err = p.stderr.read()
    assert f"pgrc-resume {d}" in err
    consistent(d)
    assert (d / "learning_curves.png").exists()
    resumes_to(d, reference)


def test_a_second_ctrl_c_exits_at_once_with_a_consistent_journal(reference, tmp_path):
    d = tmp_path / "run"
    p = start(PAPER_SYN, d)
    wait_for(p, d, 200)
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C: the whole process group
    time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=30) == 130  # at once: the second Ctrl-C does not wait for the experiments under way
    lines = (d / "evaluations.jsonl").read_bytes().splitlines(keepends=True)
    assert lines and all(l.endswith(b"\n") for l in lines)
    [json.loads(l) for l in lines]
    if (d / "results.json").exists():  # the first Ctrl-C may have had time to write it
        consistent(d)
    resumes_to(d, reference)


def test_sigterm_stops_the_process_workers_before_the_run_exits(tmp_path):
    d = tmp_path / "run"
    p = start(SOCCER, d)
    wait_for(p, d, 2, timeout=240)
    children = [int(x) for x in subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True,
                                                text=True).stdout.split()]
    # the process evaluator's workers (plain subprocesses running pgrc.evaluation.workers._worker_main)
    workers = [c for c in children if "_worker_main" in Path(f"/proc/{c}/cmdline").read_text()]
    assert workers, "the process evaluator has workers"
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=60) == 143
    # the run stops its workers (a stop message, then a kill after 3 s) before it exits: none is left
    left = [w for w in workers if alive(w)]
    assert not left, f"workers {left} outlived the run"
    consistent(d)


@pytest.mark.parametrize("mode", ["connect", "spawn"])
def test_a_rerun_sink_without_a_viewer_is_dropped_in_one_line_and_the_run_ends(tmp_path, mode, monkeypatch):
    d = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}
    args = ["scenario=synthetic", "evaluator=serial", f"rerun={mode}", "rerun.url=rerun+http://127.0.0.1:1/proxy",
            "budget.factor=2", "final.repeats=1", "progress=false", f"hydra.run.dir={d}"]
    t = time.monotonic()
    r = subprocess.run(command("pgrc") + args, capture_output=True, text=True, env=env, timeout=120)
    wall = time.monotonic() - t
    assert r.returncode == 0, r.stderr
    dropped = [l for l in r.stderr.splitlines() if "RerunSink" in l]
    assert len(dropped) == 1 and "dropped" in dropped[0]
    assert json.loads((d / "results.json").read_text())["status"] == "ok"
    assert wall < 60
