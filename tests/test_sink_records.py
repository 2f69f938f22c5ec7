"""What a sink receives, as docs/writing-plugins.md ("Sinks") says: every evaluation the journal
holds, the final re-evaluations (role final, no index) that it does not, every iteration; and
after pgrc-resume, the records the run's journal already held again, marked ``replayed``, so a
sink that appends to a file of its own can skip them. Synthetic world, in process, small budgets."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from conftest import PAPER, UNUSED

from pgrc.api import run
from pgrc.config import BudgetConfig, FinalConfig, RunConfig
from pgrc.runs.sinks import Sink


class Appending(Sink):
    """A sink that keeps what it is sent (as one appending to its own file would)."""

    def __init__(self) -> None:
        self.evaluations: list[dict] = []
        self.iterations: list[dict] = []

    def evaluation(self, record, traces):
        self.evaluations.append(record)

    def iteration(self, record):
        self.iterations.append(record)


def small() -> RunConfig:
    return RunConfig(scenario={"name": "synthetic", "options": {}}, strategies={"S4": PAPER["S4"]},
                     extra_parameters=UNUSED, progress=False, seed=1, repeats=1, layers=[1],
                     budget=BudgetConfig(factor=2), final=FinalConfig(repeats=2))


def journal(d: Path, name: str) -> list[dict]:
    return [json.loads(line) for line in (d / name).read_text().splitlines()]


def keys(records) -> list[tuple]:
    """What identifies a record (the journal's lines also carry their hash chain)."""
    return [(r.get("index"), r.get("session"), r.get("iteration"), r.get("role"), r.get("fitness")) for r in records]


def cut(path: Path, lines: int) -> None:
    """The file as a kill -9 leaves it after ``lines`` whole lines."""
    path.write_bytes(b"".join(path.read_bytes().splitlines(keepends=True)[:lines]))


def test_a_sink_gets_the_journal_the_final_re_evaluations_and_after_a_resume_the_replayed_ones_marked(tmp_path):
    ref, first = tmp_path / "ref", Appending()
    run(small(), ref, extra_sinks=[first])
    evals, iters = journal(ref, "evaluations.jsonl"), journal(ref, "iterations.jsonl")
    learning = [r for r in first.evaluations if r["role"] != "final"]
    final = [r for r in first.evaluations if r["role"] == "final"]
    assert keys(learning) == keys(evals)  # the journal's lines, in order
    assert final and all(r.get("index") is None for r in final)  # not in the journal: results.json has them
    assert len(first.iterations) == len(iters) and not any("replayed" in r for r in first.evaluations + first.iterations)
    assert {r["role"] for r in evals} <= {"policy", "center", "contiguity", "race", "probe"}

    # a run killed after 7 evaluations and 1 iteration, resumed
    d = tmp_path / "cut"
    shutil.copytree(ref, d)
    (d / "results.json").unlink()
    cut(d / "evaluations.jsonl", 7)
    cut(d / "iterations.jsonl", 1)
    again = Appending()
    run(small(), d, extra_sinks=[again], resume=True)
    marked = [r for r in again.evaluations if r.get("replayed")]
    assert [r["index"] for r in marked] == list(range(7))
    assert keys(r for r in again.evaluations if not r.get("replayed") and r["role"] != "final") == keys(evals[7:])
    assert sum(bool(r.get("replayed")) for r in again.iterations) == 1 and len(again.iterations) == len(iters)
    assert keys(journal(d, "evaluations.jsonl")) == keys(evals)  # the journal itself holds each evaluation once
