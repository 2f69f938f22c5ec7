"""Resume by replay: a run cut anywhere (as kill -9 leaves it) and resumed ends as an uninterrupted one.

A killed run's directory is its journal's prefix (records are appended and flushed one whole line
at a time, the last one possibly torn), no results.json. The in-process tests make exactly that
state by cutting a finished run's files; one test kills a real ``pgrc`` with SIGKILL
(``experiments/check_resume.py --tiny``). Synthetic world, small budgets.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import PAPER, UNUSED, command

from pgrc.api import run
from pgrc.config import BudgetConfig, EvaluatorConfig, FinalConfig, RunConfig, schema
from pgrc.errors import ConfigError
from pgrc.runs.records import scrub  # the comparison experiments/check_resume.py makes
from pgrc.runs.resume import ResumeError, load_config

pytestmark = pytest.mark.slow  # runs killed and resumed through the console scripts

ROOT = Path(__file__).resolve().parent.parent


def lines(path: Path) -> list[bytes]:
    return path.read_bytes().splitlines(keepends=True)


def small(**kw) -> RunConfig:
    base = dict(strategies=PAPER, extra_parameters=UNUSED, progress=False, seed=3, repeats=2,
                budget=BudgetConfig(factor=2), final=FinalConfig(repeats=2))
    base.update(kw)
    return RunConfig(**base)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref") / "run"
    results = run(small(), d)
    return d, results


def cut(ref: Path, dst: Path, evaluations: int, iterations: int, torn: int = 0) -> None:
    """``dst``: ``ref`` as a kill -9 after ``evaluations`` journal lines (+ ``torn`` bytes of the next)."""
    shutil.copytree(ref, dst)
    (dst / "results.json").unlink()
    ev = lines(dst / "evaluations.jsonl")
    (dst / "evaluations.jsonl").write_bytes(b"".join(ev[:evaluations]) + ev[evaluations][:torn])
    it = lines(dst / "iterations.jsonl")
    (dst / "iterations.jsonl").write_bytes(b"".join(it[:iterations]))


def same_run(a: Path, b: Path, evaluator_changed: bool = False) -> None:
    ra, rb = json.loads((a / "results.json").read_text()), json.loads((b / "results.json").read_text())
    if evaluator_changed:
        assert ra["config"].pop("evaluator") != rb["config"].pop("evaluator")
    assert scrub(ra) == scrub(rb)
    for name in ("evaluations.jsonl", "iterations.jsonl"):
        ja = [json.loads(l) for l in lines(a / name)]
        jb = [json.loads(l) for l in lines(b / name)]
        assert len(ja) == len(jb), name
        assert scrub(ja) == scrub(jb), name


@pytest.mark.parametrize("evaluations,iterations,torn", [(0, 0, 0), (1, 0, 40), (37, 2, 0), (150, 9, 17)])
def test_a_cut_run_resumes_to_the_uninterrupted_result(reference, tmp_path, evaluations, iterations, torn):
    ref, _ = reference
    d = tmp_path / "run"
    cut(ref, d, evaluations, iterations, torn)
    run(small(), d, resume=True)
    same_run(ref, d)


def test_the_last_records_of_the_journal_are_replayed_not_run_again(reference, tmp_path):
    """Journaled experiments come back from the journal: their wall times are the first part's."""
    ref, _ = reference
    d = tmp_path / "run"
    cut(ref, d, 100, 5)
    run(small(), d, resume=True)
    assert lines(d / "evaluations.jsonl")[:100] == lines(ref / "evaluations.jsonl")[:100]  # byte for byte


def test_resume_with_another_evaluator_gives_the_same_run(reference, tmp_path):
    ref, _ = reference
    d = tmp_path / "run"
    cut(ref, d, 120, 6)
    run(small(evaluator=EvaluatorConfig(name="process", workers=2)), d, resume=True)
    same_run(ref, d, evaluator_changed=True)


def test_a_used_directory_is_refused_by_the_api(reference, tmp_path):
    ref, _ = reference
    with pytest.raises(ConfigError, match="already holds a run.*pgrc-resume"):
        run(small(), ref)


def test_a_replay_that_diverges_from_the_journal_stops_before_writing(reference, tmp_path):
    ref, _ = reference
    d = tmp_path / "run"
    cut(ref, d, 60, 3)
    before = (d / "evaluations.jsonl").read_bytes()
    with pytest.raises(ResumeError, match="diverged"):
        run(small(seed=4), d, resume=True)  # another seed: other experiments than the journal's
    assert (d / "evaluations.jsonl").read_bytes() == before


def test_run_json_holds_config_and_provenance(reference):
    ref, results = reference
    snap = json.loads((ref / "run.json").read_text())
    assert load_config(ref) == small()
    prov = results["provenance"]
    assert {"python", "pgrc", "mujoco", "numpy"} <= set(prov["versions"])
    assert prov["host"]["cpus"] >= 1 and prov["command"]
    assert prov["git"] is None or len(prov["git"]["commit"]) == 40  # a checkout: its commit
    assert snap["provenance"]["started"] == prov["started"]


def test_a_resume_may_change_the_evaluator_but_not_what_is_computed(reference):
    ref, _ = reference
    assert load_config(ref, ["evaluator.workers=3"]).evaluator["workers"] == 3
    with pytest.raises(ConfigError, match="only evaluator"):
        load_config(ref, ["seed=9"])


def test_rerun_recording_continues_in_a_second_part_with_the_same_recording_id(tmp_path):
    from rerun.chunk import RrdReader

    base = small(budget=BudgetConfig(factor=2), final=FinalConfig(repeats=1))
    # the Rerun sink's options in its own config group, as the command line has them (pgrc.config.schema)
    cfg = schema(["rerun"])(**{**vars(base), "sinks": ["journal", "plots", "progress", "rerun"],
                               "rerun": {"mode": "save", "rollouts": "none"}})
    ref = tmp_path / "ref"
    run(cfg, ref)
    d = tmp_path / "run"
    cut(ref, d, 30, 1)
    run(cfg, d, resume=True)
    same_run(ref, d)
    (first,), (second,) = RrdReader(d / "pgrc.rrd").recordings(), RrdReader(d / "pgrc.part2.rrd").recordings()
    assert (first.application_id, first.recording_id) == (second.application_id, second.recording_id)


# -- the command line --------------------------------------------------------------------------

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2", "progress=false"]


def test_pgrc_refuses_a_used_run_dir_in_one_line_and_writes_nothing(tmp_path):
    d = tmp_path / "run"
    first = subprocess.run(command("pgrc") + SMALL + [f"hydra.run.dir={d}"], capture_output=True, text=True, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    state = {p: p.read_bytes() for p in d.rglob("*") if p.is_file()}
    again = subprocess.run(command("pgrc") + SMALL + ["seed=2", f"hydra.run.dir={d}"], capture_output=True, text=True,
                           cwd=tmp_path)
    assert again.returncode == 2
    (line,) = again.stderr.strip().splitlines()
    assert f"pgrc-resume {d}" in line and "fresh directory" in line
    assert {p: p.read_bytes() for p in d.rglob("*") if p.is_file()} == state


def test_pgrc_resume_of_a_finished_run_does_nothing(reference):
    ref, _ = reference
    before = (ref / "results.json").read_bytes()
    r = subprocess.run(command("pgrc-resume") + [str(ref)], capture_output=True, text=True)
    assert r.returncode == 0 and "finished already" in r.stderr
    assert (ref / "results.json").read_bytes() == before


def test_pgrc_resume_names_what_is_missing(tmp_path):
    r = subprocess.run(command("pgrc-resume") + [str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "holds no pgrc run" in r.stderr


def test_pgrc_resume_continues_every_unfinished_run_of_a_multirun(tmp_path):
    sweep = tmp_path / "sweep"
    r = subprocess.run(command("pgrc") + ["-m"] + SMALL + ["seed=1,2", f"hydra.sweep.dir={sweep}"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    runs = sorted(p.parent for p in sweep.glob("*/run.json"))
    assert len(runs) == 2
    keep = tmp_path / "keep"
    shutil.copytree(runs[1], keep)
    ev = lines(runs[1] / "evaluations.jsonl")
    (runs[1] / "evaluations.jsonl").write_bytes(b"".join(ev[:50]) + ev[50][:9])
    (runs[1] / "results.json").unlink()
    done_before = (runs[0] / "results.json").read_bytes()
    r = subprocess.run(command("pgrc-resume") + [str(sweep)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "finished already" in r.stderr
    assert (runs[0] / "results.json").read_bytes() == done_before
    same_run(keep, runs[1])


def test_check_resume_kills_a_real_run_and_resumes_it(tmp_path):
    """experiments/check_resume.py in its tiny mode: SIGKILL a real pgrc once, resume, compare."""
    r = subprocess.run([sys.executable, str(ROOT / "experiments" / "check_resume.py"), "--tiny", "--points", "1",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1/1 resumed runs identical" in r.stdout


def test_a_replayed_iteration_that_differs_from_the_file_is_reported_once(reference, tmp_path, capsys):
    ref, _ = reference
    d = tmp_path / "run"
    cut(ref, d, 80, 4)
    from pgrc.runs.journal import CHAIN, chained, genesis

    # the file as another version of the code would have written it: line 2 differs, its chain intact
    records = [json.loads(line) for line in lines(d / "iterations.jsonl")]
    records[1]["center_fitness"] = -1.0
    out, previous = [], genesis("iterations.jsonl")
    for rec in records:
        rec.pop(CHAIN)
        line, previous = chained(rec, previous)
        out.append(line + "\n")
    (d / "iterations.jsonl").write_text("".join(out))
    run(small(), d, resume=True)
    err = capsys.readouterr().err
    assert err.count("iterations.jsonl line 2 differs from its replay") == 1
    assert json.loads(lines(d / "iterations.jsonl")[1])["center_fitness"] == -1.0  # the file keeps its line
