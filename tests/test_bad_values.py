"""Values that used to get through: a manual run's answers (pgrc-tell, the one check every front
end calls), the progress line's environment variable, a run none of whose kick experiments ran,
and the one-line refusals of pgrc-tell and pgrc-bench.

The manual cases answer a bridge run stopped while its first experiments wait (``pgrc
experiment=robot ... evaluator.ask=bridge evaluator.wait_s=1``) and check that a refused answer is
one line naming the key and what is valid, exit code 2, and that nothing was written
(``answers.jsonl`` unchanged). The option cases of ``pgrc`` itself are in tests/test_bad_inputs.py.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from conftest import command

from pgrc.errors import PgrcError
from pgrc.evaluation.answers import AnswerError, check_answer

PLUGINS = str(Path(__file__).parent / "plugins")
SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2", "progress=false"]


def run(script: str, args: list[str], cwd: Path, timeout: float = 120, **env: str) -> subprocess.CompletedProcess:
    environ = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [PLUGINS, os.environ.get("PYTHONPATH")])),
               **env}
    return subprocess.run(command(script) + args, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=environ)


def one_line(proc: subprocess.CompletedProcess, prefix: str) -> str:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and len(lines) == 1, proc.stderr
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


# -- the check itself (no process) ------------------------------------------------------------------

ENTRY = {"id": 3, "seed": 11, "chain": ["aligning_approach"], "roles": ["approach"], "terms": {"approach": 1.0},
         "measurements": {"approach": ["roll_std", "ready_distance"]},
         "fields": {"roll_std": {"kind": "number", "unit": "rad", "meaning": "σ of the roll", "low": 0.0,
                                 "high": 3.14159, "low_open": False, "high_open": False}}}


def test_check_answer_names_each_key_at_fault_with_its_range():
    with pytest.raises(AnswerError) as e:
        check_answer(ENTRY, ["roll_std=1e200", "ready_distance=nan", "approach.duration=-2"])
    assert isinstance(e.value, PgrcError) and "\n" not in str(e.value)
    assert set(e.value.fields) == {"roll_std", "ready_distance", "approach.duration"}
    assert "outside [0, 3.14159] rad" in e.value.fields["roll_std"]
    assert "not finite" in e.value.fields["ready_distance"]  # an undeclared key still takes finite values only
    assert "[0, 3600] s" in e.value.fields["approach.duration"]
    answer = check_answer(ENTRY, {"roll_std": "0.1", "ready_distance": "0.2"})  # a form's mapping
    assert answer == {"id": 3, "seed": 11, "terms": {}, "measurements": {"roll_std": 0.1, "ready_distance": 0.2}}


@pytest.mark.parametrize("given,failed,words", [
    (["approach=0.3", "approach=0.4"], None, ["approach is given twice", "give each key once"]),
    (["approach=0.3"], "fell", ["failed experiment takes a reason only", "approach"]),
    ([], None, ["give the terms"]),
    (["approach"], None, ["give key=value"]),
    (["approach=0.5", "speed=2"], None, ["unknown key 'speed'", "approach.duration"]),
])
def test_check_answer_refuses_what_would_be_lost_or_guessed(given, failed, words):
    with pytest.raises(AnswerError) as e:
        check_answer(ENTRY, given, failed=failed)
    assert all(w in str(e.value) for w in words), str(e.value)


# -- pgrc-tell ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def waiting(tmp_path_factory) -> Path:
    """A synthetic bridge run stopped while experiments 1 and 2 (approach: its measurement 'value') wait."""
    d = tmp_path_factory.mktemp("manual") / "run"
    r = run("pgrc", ["experiment=robot", "scenario=synthetic", "progress=false", "layers=[]", "evaluator.ask=bridge",
                     "evaluator.wait_s=1", f"hydra.run.dir={d}"], d.parent)
    assert r.returncode == 75, r.stderr
    return d


TELL = {  # id: (words after RUN_DIR, words the one line must contain)
    "a huge measurement": (["1", "value=1e308"], ["value=1e308", "outside [0, 1]"]),
    "a nan measurement": (["1", "value=nan"], ["value=nan", "not finite"]),
    "an infinite measurement": (["1", "value=inf"], ["value=inf", "not finite"]),
    "a negative measurement": (["1", "value=-0.5"], ["value=-0.5", "outside [0, 1]"]),
    "a word for a number": (["1", "value=true"], ["value=true", "a number in [0, 1]"]),
    "a key given twice": (["1", "value=0.3", "value=0.4"], ["value is given twice"]),
    "a score with --failed": (["1", "value=0.5", "--failed", "fell"], ["a failed experiment takes a reason only"]),
    "a score as --failed's reason": (["1", "--failed", "value=0.5"], ["--failed 'value=0.5'", "no scores"]),
    "a negative duration": (["1", "value=0.5", "approach.duration=-1"], ["approach.duration=-1", "[0, 3600] s"]),
    "an unknown outcome": (["1", "value=0.5", "approach.outcome=meh"], ["approach.outcome=meh", "done, timeout, fell"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(TELL), ids=list(TELL))
def test_pgrc_tell_refuses_a_bad_answer_in_one_line_and_writes_nothing(case, waiting):
    words, expected = TELL[case]
    before = (waiting / "answers.jsonl").read_bytes() if (waiting / "answers.jsonl").exists() else None
    line = one_line(run("pgrc-tell", [str(waiting), *words], waiting.parent), "pgrc-tell: error: experiment 1: ")
    assert all(w in line for w in expected), line
    after = (waiting / "answers.jsonl").read_bytes() if (waiting / "answers.jsonl").exists() else None
    assert after == before


@pytest.mark.slow
def test_pgrc_tell_and_ask_name_themselves_on_a_directory_without_a_run(tmp_path):
    (tmp_path / "regular").write_text("a regular file\n")
    for script, args in (("pgrc-tell", ["1", "value=0.5"]), ("pgrc-ask", [])):
        line = one_line(run(script, [str(tmp_path / "regular"), *args], tmp_path), f"{script}: error: ")
        assert "holds no pgrc run" in line
    assert "required" in one_line(run("pgrc-tell", [], tmp_path), "pgrc-tell: error: ")  # argparse's, one line


@pytest.mark.slow
def test_a_soccer_measurement_that_overflowed_is_refused_with_its_unit(tmp_path):
    """roll_std=1e200 was an OverflowError traceback in f_WG (σ² overflows); now f_WG declares it in [0, π] rad."""
    d = tmp_path / "robot"
    r = run("pgrc", ["experiment=robot", "layers=[]", "progress=false", "evaluator.ask=bridge", "evaluator.wait_s=1",
                     f"hydra.run.dir={d}"], tmp_path)
    assert r.returncode == 75, r.stderr
    entry = json.loads(run("pgrc-ask", [str(d)], tmp_path).stdout)[0]
    assert entry["fields"]["roll_std"]["unit"] == "rad" and entry["fields"]["roll_std"]["high"] == pytest.approx(3.14159, abs=1e-5)
    good = ["ready_distance=0.1", "heading_error_to_goal=0.1", "pitch_std=0.1"]
    line = one_line(run("pgrc-tell", [str(d), "1", "roll_std=1e200", *good], tmp_path), "pgrc-tell: error: ")
    assert "roll_std=1e200 is outside [0, 3.14159] rad" in line
    assert not (d / "answers.jsonl").exists()
    ok = run("pgrc-tell", [str(d), "1", "roll_std=0.05", *good], tmp_path)
    assert ok.returncode == 0 and "fitness" in ok.stdout, ok.stderr


# -- the run's environment, its status, pgrc-bench -----------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("value", ["0", "-1", "nan", "abc", "inf"])
def test_a_bad_progress_interval_is_refused_before_the_run_directory_exists(value, tmp_path):
    d = tmp_path / "run"
    line = one_line(run("pgrc", SMALL + [f"hydra.run.dir={d}"], tmp_path, PGRC_PROGRESS_EVERY=value), "pgrc: error: ")
    assert f"PGRC_PROGRESS_EVERY={value!r}" in line and "[1, 86400]" in line
    assert not d.exists()


@pytest.mark.slow
def test_a_strategy_none_of_whose_kicks_ran_fails_the_run(tmp_path):
    """A kick that raises in every experiment: 48 of 305 experiments, under faults.max_failure_rate, ended ok."""
    d = tmp_path / "run"
    r = run("pgrc", SMALL + ["plugins=[raising_kick]", "strategies={S1:[fast_approach,rotational_carry,raising_kick]}",
                             f"hydra.run.dir={d}"], tmp_path)
    line = one_line(r, "pgrc: error: ")
    assert "strategy S1" in line and "L3.0" in line and "servo overload" in line
    res = json.loads((d / "results.json").read_text())
    assert res["status"] == "failed" and res["error"] in line
    assert res["strategies"]["S1"]["status"] == "failed"
    layer3 = res["strategies"]["S1"]["layers"]["3"]
    layer1 = res["strategies"]["S1"]["layers"]["1"]  # its walk ran (its races run whole chains: some failed)
    assert layer3["experiments"] == layer3["failed_experiments"] > 0 and layer1["failed_experiments"] < layer1["experiments"]
    assert 0 < res["failed_share"] < 0.5  # under faults.max_failure_rate: the run went on to its end


@pytest.mark.slow
@pytest.mark.parametrize("args,words", [(["nosuch"], ["no study 'nosuch'"]),
                                        (["--seeds", "x", "bad_values"], ["--seeds", "invalid int value"]),
                                        ([], ["name a study"])])
def test_pgrc_bench_refuses_in_one_line(args, words, tmp_path):
    line = one_line(run("pgrc-bench", args, tmp_path), "pgrc-bench: error: ")
    assert all(w in line for w in words), line
