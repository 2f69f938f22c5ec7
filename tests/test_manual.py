"""evaluator=manual: scores from a person at the terminal or a bridge through pgrc-ask / pgrc-tell.

The end-to-end test drives the paper's robot protocol (experiment=robot) on the synthetic world
with a scripted supervisor (tests/supervisor.py) that runs each pending experiment in the world
itself and tells its terms through ``pgrc-tell``; the run is killed with SIGKILL in the middle,
resumed, and must end as the same run with ``evaluator=serial``.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import command

from pgrc.runs import records
from pgrc.evaluation.experiment import Job
from pgrc.evaluation.answers import Scorer, parse_pairs, terms_from
from pgrc.world import Phase, Trace

pytestmark = pytest.mark.slow  # pgrc-ask/pgrc-tell and a supervisor as subprocesses

HERE = Path(__file__).resolve().parent
ROBOT = ["experiment=robot", "scenario=synthetic", "progress=false"]


def env(**extra: str) -> dict[str, str]:
    return {**os.environ, **extra}


# "unread": a simulated experiment reports the parameters it did not read, one scored outside cannot
def scrub(obj, drop=("wall_time", "provenance", "summary", "sim_time", "evaluator", "chain", "digest", "unread")):
    return records.scrub(obj, drop)


# -- scoring -----------------------------------------------------------------------------------


def test_measurements_are_scored_by_the_worlds_own_term(registry):
    from pgrc_plugins.fitness.soccer.kick import KickTerm

    scorer = Scorer(registry, "soccer")
    chain = ("aligning_approach", "gradual_reach", "head_straight_kick")
    assert set(scorer.needs("kick", chain)) == {"kick_progress", "kick_goal_distance", "kick_angle_error",
                                                 "kick_travel", "kick_head_gap", "goal", "head_strike"}
    data = {"kick_progress": 0.6, "kick_goal_distance": 1.2, "kick_angle_error": 0.1, "kick_travel": 0.6, "goal": False,
            "head_strike": True}
    answer = terms_from(parse_pairs([f"{k}={v}" for k, v in data.items()] + ["approach=0.5", "control=0.25"]),
                        ["approach", "control", "kick"])
    job = Job(chain, {}, {"approach": 1.0, "control": 1.0, "kick": 2.0}, seed=11)
    out = scorer.outcome(job, answer)
    expected = KickTerm().score(Trace([Phase("head_straight_kick", "kick", 0, 1, "done", data)]))
    assert out.status == "ok" and out.terms["kick"] == pytest.approx(expected) and expected > 0
    assert out.fitness == pytest.approx(0.5 + 0.25 + 2 * expected)
    fell = scorer.outcome(job, {**answer, "measurements": {**answer["measurements"], "kick.outcome": "fell"}})
    assert fell.terms["kick"] == 0.0  # a kick that fell scores 0, as in the simulator


def test_an_answer_missing_a_measurement_names_it(registry):
    scorer = Scorer(registry, "soccer")
    chain = ["aligning_approach", "gradual_reach", "head_straight_kick"]
    entry = {"terms": {"kick": 1.0}, "roles": ["approach", "control", "kick"], "chain": chain,
             "measurements": {"kick": scorer.needs("kick", chain)}}
    assert "missing kick_angle_error" in scorer.check(entry, {"measurements": {"kick_progress": 1, "kick_goal_distance": 1}}) \
        or "missing" in scorer.check(entry, {"measurements": {"kick_progress": 1}})
    assert "unknown key 'speed'" in scorer.check(entry, {"terms": {"kick": 0.3}, "measurements": {"speed": 2}})
    assert scorer.check(entry, {"terms": {"kick": 0.3}}) == ""
    with pytest.raises(ValueError, match="not a number"):
        parse_pairs(["kick=lots"])


# -- the terminal --------------------------------------------------------------------------------


def test_terminal_answers_with_undo_later_and_failed(tmp_path):
    d = tmp_path / "run"
    script = "\n".join([
        "?", "approach=0.5", "u", "approach=0.6", "bogus=1", "approach=0.7", "",       # layer 1: ids 1, 2
        "l", "f slipped on the carpet", "approach=0.8 control=0.4", "",              # layer 2: ids 3, 4
        "approach=0.1 control=0.2 kick=0.3", "approach=0.1 control=0.2 kick=0.4",    # layer 3: ids 5, 6
        "u", "approach=0.1 control=0.2 kick=0.5", "",
    ]) + "\n"
    r = subprocess.run(command("pgrc") + ROBOT + ["layers=[]", "evaluator.ask=terminal", f"hydra.run.dir={d}"],
                       input=script, text=True,
                       capture_output=True, env=env(), timeout=120)
    assert r.returncode == 0, r.stderr
    assert "unknown key 'bogus'" in r.stderr and "strategy S4" in r.stderr
    records = [json.loads(l) for l in (d / "evaluations.jsonl").read_text().splitlines()]
    assert [r_["fitness"] for r_ in records] == pytest.approx([0.65, 0.6, 0.7])
    assert [e["status"] for e in records[1]["experiments"]] == ["ok", "failed"]
    assert "slipped on the carpet" in records[1]["experiments"][1]["error"]
    answers = [json.loads(l) for l in (d / "answers.jsonl").read_text().splitlines()]
    assert sum(1 for a in answers if a.get("undo")) == 2  # both undos journaled before anything was used
    assert json.loads((d / "pending.json").read_text())["experiments"] == []


def test_end_of_input_stops_the_run_to_be_resumed(tmp_path):
    d = tmp_path / "run"
    r = subprocess.run(command("pgrc") + ROBOT + ["layers=[]", "evaluator.ask=terminal", f"hydra.run.dir={d}"],
                       input="approach=0.5\n",
                       text=True, capture_output=True, env=env(), timeout=120)
    assert r.returncode == 75, r.stderr
    assert json.loads((d / "results.json").read_text())["status"] == "interrupted"
    r = subprocess.run(command("pgrc-resume") + [str(d)], input="approach=0.7\n\napproach=0.8 control=0.4\n"
                       "approach=0.8 control=0.4\n\n" + "approach=0.1 control=0.2 kick=0.3\n" * 2 + "\n",
                       text=True, capture_output=True, env=env(), timeout=120)
    assert r.returncode == 0, r.stderr
    records = [json.loads(l) for l in (d / "evaluations.jsonl").read_text().splitlines()]
    assert [r_["fitness"] for r_ in records] == pytest.approx([0.6, 1.2, 0.6])  # id 1's first answer was kept


# -- pgrc-ask / pgrc-tell and the robot protocol, end to end --------------------------------------


def test_pgrc_tell_refuses_what_is_not_pending(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    (d / "run.json").write_text("{}")
    r = subprocess.run(command("pgrc-tell") + [str(d), "3", "kick=0.5"], capture_output=True, text=True)
    assert r.returncode == 2 and "experiment 3 is not pending" in r.stderr
    r = subprocess.run(command("pgrc-ask") + [str(d)], capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout) == []


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """A simulator-learned start for the robot protocol: a tiny synthetic run."""
    d = tmp_path_factory.mktemp("sim") / "run"
    r = subprocess.run(command("pgrc") + ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2",
                                          "final.repeats=1", "progress=false", f"hydra.run.dir={d}"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return d


def test_robot_protocol_driven_by_a_supervisor_killed_and_resumed(tmp_path, simulated):
    args = ROBOT + ["budget.factor=1", f"start={simulated}"]
    ref = tmp_path / "serial"
    r = subprocess.run(command("pgrc") + args + ["evaluator=serial", f"hydra.run.dir={ref}"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr

    d = tmp_path / "robot"
    bridge = env()
    p = subprocess.Popen(command("pgrc") + args + ["evaluator.ask=bridge", f"hydra.run.dir={d}"], env=bridge, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    sup = [sys.executable, str(HERE / "supervisor.py"), str(d)]
    s = subprocess.run(sup + ["--max", "20"], capture_output=True, text=True, timeout=300)
    assert s.returncode == 0, s.stderr
    deadline = time.monotonic() + 60  # the run takes the answers in, then waits for more: kill it there
    while not (d / "evaluations.jsonl").exists() or (d / "evaluations.jsonl").read_bytes().count(b"\n") < 3:
        assert p.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    assert not (d / "results.json").exists()

    q = subprocess.Popen(command("pgrc-resume") + [str(d)], env=bridge, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    s = subprocess.run(sup, capture_output=True, text=True, timeout=600)
    assert q.wait(timeout=120) == 0, q.stderr.read()
    a, b = json.loads((ref / "results.json").read_text()), json.loads((d / "results.json").read_text())
    assert scrub(a) == scrub(b)
    assert b["config"]["evaluator"]["name"] == "manual" and b["strategies"]["S4"]["layers"]["3"]["budget"] == 24
    ja = [json.loads(l) for l in (ref / "evaluations.jsonl").read_text().splitlines()]
    jb = [json.loads(l) for l in (d / "evaluations.jsonl").read_text().splitlines()]
    assert scrub(ja) == scrub(jb)
    answers = [json.loads(l) for l in (d / "answers.jsonl").read_text().splitlines()]
    assert len({a_["id"] for a_ in answers}) == b["experiments"]  # every experiment answered once, none again


def test_a_bridge_run_stops_after_waiting_and_resumes_with_the_answers_given_meanwhile(tmp_path):
    d = tmp_path / "run"
    bridge = env()
    r = subprocess.run(command("pgrc") + ROBOT + ["layers=[]", "evaluator.ask=bridge", "evaluator.wait_s=1",
                                                  f"hydra.run.dir={d}"], capture_output=True,
                       text=True, env=bridge, timeout=120)
    assert r.returncode == 75, r.stderr
    assert "pgrc-resume" in r.stderr and json.loads((d / "results.json").read_text())["status"] == "interrupted"
    pending = json.loads(subprocess.run(command("pgrc-ask") + [str(d)], capture_output=True, text=True).stdout)
    assert [e["id"] for e in pending] == [1, 2] and pending[0]["strategies"] == ["S4"]
    assert pending[0]["terms"] == {"approach": 1.0} and pending[0]["params"]
    for words in (["1", "approach=0.5"], ["next", "approach=0.6"]):
        t = subprocess.run(command("pgrc-tell") + [str(d), *words], capture_output=True, text=True)
        assert t.returncode == 0 and "journaled" in t.stdout, t.stderr
    bad = subprocess.run(command("pgrc-tell") + [str(d), "2", "kick=0.5"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown key 'kick'" in bad.stderr
    r = subprocess.run(command("pgrc-resume") + [str(d)], capture_output=True, text=True, env=bridge, timeout=120)
    assert r.returncode == 75, r.stderr  # layer 1 answered; it waits for layer 2 now
    records = [json.loads(l) for l in (d / "evaluations.jsonl").read_text().splitlines()]
    assert [x["fitness"] for x in records] == pytest.approx([0.55])
    assert [e["id"] for e in json.loads((d / "pending.json").read_text())["experiments"]] == [3, 4]


@pytest.fixture(scope="module")
def stopped_bridge_run(tmp_path_factory):
    """A bridge run stopped while experiments 1 and 2 (approach only) wait for answers (made once a module)."""
    d = tmp_path_factory.mktemp("waiting") / "run"
    r = subprocess.run(command("pgrc") + ROBOT + ["layers=[]", "evaluator.ask=bridge", "evaluator.wait_s=1",
                                                  f"hydra.run.dir={d}"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 75, r.stderr
    return d


@pytest.fixture
def waiting(stopped_bridge_run, tmp_path):
    """That run, copied for the test (which answers into it)."""
    d = tmp_path / "run"
    shutil.copytree(stopped_bridge_run, d, symlinks=True)
    return d


def tell(d: Path, *words: str) -> subprocess.CompletedProcess:
    return subprocess.run(command("pgrc-tell") + [str(d), *words], capture_output=True, text=True, timeout=60)


def refused(r: subprocess.CompletedProcess) -> str:
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("pgrc-tell: error: "), r.stderr
    return lines[0]


def test_pgrc_tell_refuses_scores_outside_the_unit_interval_and_answers_twice(waiting):
    d = waiting
    for score in ("5", "-1", "1e308"):
        line = refused(tell(d, "1", f"approach={score}"))
        assert f"approach={score} " in line and "outside [0, 1]" in line
    assert "no answer to withdraw" in refused(tell(d, "1", "--undo"))
    assert "no answer to replace" in refused(tell(d, "1", "--replace", "approach=0.5"))
    assert tell(d, "1", "approach=0.5").returncode == 0
    line = refused(tell(d, "1", "approach=0.9"))
    assert "answered already" in line and "approach=0.5" in line and "--undo" in line and "--replace" in line
    assert tell(d, "1", "--replace", "approach=0.7").returncode == 0
    assert tell(d, "1", "--undo").stdout.strip().endswith("answer withdrawn")
    assert tell(d, "1", "approach=0.4").returncode == 0
    answers = [json.loads(line) for line in (d / "answers.jsonl").read_text().splitlines()]
    assert [(a.get("terms"), a.get("undo")) for a in answers] == [
        ({"approach": 0.5}, None), ({"approach": 0.7}, None), (None, True), ({"approach": 0.4}, None)]


def test_of_concurrent_tells_for_one_experiment_exactly_one_is_journaled(waiting):
    d = waiting
    procs = [subprocess.Popen(command("pgrc-tell") + [str(d), "2", f"approach=0.{k}"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in range(1, 7)]
    results = [(p.wait(timeout=60), p.stdout.read(), p.stderr.read()) for p in procs]
    winners = [r for r in results if r[0] == 0]
    assert len(winners) == 1 and "journaled" in winners[0][1], results
    for code, _, err in results:
        if code != 0:
            assert code == 2 and len(err.strip().splitlines()) == 1 and "answered already" in err, err
    answers = [json.loads(line) for line in (d / "answers.jsonl").read_text().splitlines()]
    assert len(answers) == 1 and answers[0]["id"] == 2
