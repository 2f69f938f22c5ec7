"""Odd files where a tool reads or writes a run's files, an edited results.json, and code planted in the
working directory for a library's workers (docs/resume.md, "What pgrc trusts").

Every tool reads a run file only as a bounded regular file (a FIFO is never waited on, ``/dev/zero`` never
read to exhaustion, JSON nested too deep is one line), writes its own output never through a link and
never over a run's files, and refuses a results.json whose digest does not match: one line, exit 2.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import command, hydra_run

pytestmark = pytest.mark.slow  # the console scripts run on real (hostile) run directories

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=1", "progress=false"]
TIMEOUT = 120  # a tool that waits on a FIFO would wait forever: it must be refused long before this


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("unsafe") / "run"
    hydra_run(run, SMALL)
    return run


def copy(finished: Path, tmp_path: Path, name: str = "run") -> Path:
    run = tmp_path / name
    shutil.copytree(finished, run)
    return run


def unfinished(finished: Path, tmp_path: Path) -> Path:
    """The run as a kill -9 halfway through leaves it."""
    run = copy(finished, tmp_path)
    for name in ("evaluations.jsonl", "iterations.jsonl"):
        lines = (run / name).read_bytes().splitlines(keepends=True)
        (run / name).write_bytes(b"".join(lines[: len(lines) // 2]))
    (run / "results.json").unlink()
    return run


def tool(name: str, *args, cwd: Path | None = None, scripts=None) -> subprocess.CompletedProcess:
    """The console script ``name ARGS``: installed, or forked by ``scripts`` (the forked fixture's, tests/forked.py)."""
    if scripts is not None:
        return scripts.run(name, [str(a) for a in args], cwd=cwd, timeout=TIMEOUT)
    return subprocess.run(command(name) + [str(a) for a in args], capture_output=True, text=True, timeout=TIMEOUT,
                          cwd=cwd)


MAINS = {"pgrc-compare": ("pgrc.commands.compare", "main"), "pgrc-replay": ("pgrc_plugins.rerun.replay", "main"),
         "pgrc-resume": ("pgrc.commands.resume", "main")}


def main(capsys, prog: str, *args) -> subprocess.CompletedProcess:
    """``prog ARGS`` run in this process (where nothing can hang: faster than a console script)."""
    import importlib

    module, name = MAINS[prog]
    capsys.readouterr()
    code = 0
    try:
        getattr(importlib.import_module(module), name)([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return subprocess.CompletedProcess([prog, *args], code, out.out, out.err)


def one_line(proc: subprocess.CompletedProcess, prog: str, *words: str) -> str:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{prog}: error: "), lines[0]
    assert "Traceback" not in proc.stderr and prog + ": error: " + prog + ":" not in lines[0]
    assert all(w in lines[0] for w in words), lines[0]
    return lines[0]


# -- no tool writes through a link ---------------------------------------------------------------------


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_compare_writes_its_plot_through_no_link(finished, tmp_path, link, capsys):
    run = copy(finished, tmp_path)
    outside = tmp_path / "outside.txt"
    outside.write_text("x")
    (os.symlink if link == "symlink" else os.link)(outside, run / "compare.png")
    one_line(main(capsys, "pgrc-compare", run), "pgrc-compare", "compare.png",
             "symbolic link" if link == "symlink" else "hard link")
    assert outside.read_text() == "x"


@pytest.mark.parametrize("name", ["results.json", "evaluations.jsonl", "pgrc.rrd"])
def test_replay_out_never_overwrites_a_runs_files(finished, tmp_path, name, capsys):
    run = copy(finished, tmp_path)
    (run / "pgrc.rrd").write_bytes(b"the run's own recording")
    before = (run / name).read_bytes()
    one_line(main(capsys, "pgrc-replay", run, "--out", run / name), "pgrc-replay", name)
    assert (run / name).read_bytes() == before


# -- odd files are read as data --------------------------------------------------------------------------


def test_a_fifo_where_a_tool_reads_a_run_file_is_refused_not_waited_on(finished, tmp_path, forked):
    """Each tool a process of its own (forked: tests/forked.py; pgrc-tell below runs installed)."""
    cases = [("pgrc-compare", "results.json", False), ("pgrc-replay", "results.json", False),
             ("pgrc-resume", "evaluations.jsonl", True), ("pgrc-resume", "run.json", True),
             ("pgrc-ask", "pending.json", False)]
    for i, (prog, name, cut) in enumerate(cases):
        run = unfinished(finished, tmp_path / str(i)) if cut else copy(finished, tmp_path / str(i))
        if (run / name).exists():
            (run / name).unlink()
        os.mkfifo(run / name)
        one_line(tool(prog, run, scripts=forked()), prog, str(run / name), "FIFO")


def test_a_results_json_linked_to_dev_zero_is_not_read(finished, tmp_path, forked):
    run = copy(finished, tmp_path)
    (run / "results.json").unlink()
    os.symlink("/dev/zero", run / "results.json")
    for prog in ("pgrc-compare", "pgrc-replay"):
        one_line(tool(prog, run, scripts=forked()), prog, "results.json", "device")


def test_json_nested_200k_deep_is_one_line(finished, tmp_path, capsys):
    deep = "[" * 200_000 + "]" * 200_000
    run = copy(finished, tmp_path / "a")
    (run / "results.json").write_text(deep)
    one_line(main(capsys, "pgrc-compare", run), "pgrc-compare", "nested too deep")
    run = unfinished(finished, tmp_path / "b")
    (run / "run.json").write_text(deep)
    one_line(main(capsys, "pgrc-resume", run), "pgrc-resume", "run.json", "nested too deep")


def test_tell_on_a_linked_answers_file_is_one_line(tmp_path):
    import signal
    import time

    run = tmp_path / "run"
    p = subprocess.Popen(command("pgrc") + ["experiment=robot", "scenario=synthetic", "layers=[]",
                                            "evaluator.ask=bridge", "evaluator.wait_s=120", "progress=false",
                                            f"hydra.run.dir={run}"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + TIMEOUT
        while not (run / "pending.json").is_file():
            assert time.monotonic() < deadline and p.poll() is None, "the manual run did not start"
            time.sleep(0.1)
        outside = tmp_path / "outside.jsonl"
        outside.write_text("")
        os.symlink(outside, run / "answers.jsonl")
        one_line(tool("pgrc-tell", run, "1", "value=0.5"), "pgrc-tell", "answers.jsonl", "symbolic link")
        assert outside.read_text() == ""
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=60)


# -- an edited results.json ------------------------------------------------------------------------------


def edited_results(finished: Path, tmp_path: Path) -> Path:
    run = copy(finished, tmp_path)
    results = json.loads((run / "results.json").read_text())
    results["best"]["fitness"] += 1.0
    results["strategies"][results["best"]["strategy"]]["fitness"] += 1.0
    (run / "results.json").write_text(json.dumps(results, indent=2))
    return run


def test_an_edited_fitness_is_refused_by_compare_replay_and_start_from(finished, tmp_path, capsys):
    from pgrc.errors import ConfigError

    run = edited_results(finished, tmp_path)
    for prog in ("pgrc-compare", "pgrc-replay"):
        one_line(main(capsys, prog, run), prog, "results.json does not match its digest")
    with pytest.raises(ConfigError, match=f"start.from={run}: .*results.json does not match its digest"):
        hydra_run(tmp_path / "new", SMALL + [f"start.from_={run}"])
    assert not (tmp_path / "new" / "run.json").exists()


def test_start_from_and_a_finished_runs_resume_check_the_journals_chain(finished, tmp_path, capsys):
    from pgrc.errors import ConfigError

    run = copy(finished, tmp_path)
    lines = (run / "evaluations.jsonl").read_text().splitlines(keepends=True)
    record = json.loads(lines[2])
    record["fitness"] = 0.99
    lines[2] = json.dumps(record) + "\n"
    (run / "evaluations.jsonl").write_text("".join(lines))
    one_line(main(capsys, "pgrc-resume", run), "pgrc-resume", "evaluations.jsonl line 3 does not match its digest")
    with pytest.raises(ConfigError, match="evaluations.jsonl line 3 does not match its digest"):
        hydra_run(tmp_path / "new", SMALL + [f"start.from_={run}"])


def test_start_from_a_runs_results_json_is_the_start_from_its_directory(finished, tmp_path):
    a = hydra_run(tmp_path / "a", SMALL + ["layers=[]", f"start.from_={finished}/results.json:S2"])
    b = hydra_run(tmp_path / "b", SMALL + ["layers=[]", f"start.from_={finished}:S2"])
    assert a["start"]["source"]["kind"] == "run" and a["start"]["source"]["strategy"] == "S2"
    assert a["start"]["values"] == b["start"]["values"]


# -- a resume may change where experiments run -------------------------------------------------------------


def test_a_resume_on_another_evaluator_ends_as_the_uninterrupted_run(finished, tmp_path, capsys):
    """A serial run resumed on 2 process workers, that one cut again and resumed with
    ``evaluator.name=serial`` (whose options lack the process pool's retries): both identical to the
    uninterrupted run. A person scoring the rest, or another seed, is refused."""
    from pgrc.runs.records import scrub

    def same(a: Path, b: Path) -> None:
        ra, rb = (json.loads((d / "results.json").read_text()) for d in (a, b))
        ra["config"].pop("evaluator"), rb["config"].pop("evaluator")
        assert scrub(ra) == scrub(rb)
        for name in ("evaluations.jsonl", "iterations.jsonl"):
            ja, jb = ([json.loads(line) for line in (d / name).read_text().splitlines()] for d in (a, b))
            assert scrub(ja) == scrub(jb), name

    source = finished
    for i, overrides in enumerate((["evaluator=process", "evaluator.workers=2"], ["evaluator.name=serial"])):
        run = unfinished(source, tmp_path / str(i))
        r = main(capsys, "pgrc-resume", run, *overrides, "progress=false")
        assert r.returncode == 0, r.stderr
        same(finished, run)
        assert json.loads((run / "results.json").read_text())["config"]["evaluator"]["name"] == ["process", "serial"][i]
        source = run
    run = unfinished(finished, tmp_path / "manual")
    one_line(main(capsys, "pgrc-resume", run, "evaluator=manual"), "pgrc-resume", "evaluator=manual",
             "not who scores them")
    one_line(main(capsys, "pgrc-resume", run, "seed=3"), "pgrc-resume", "override 'seed=3' is not allowed")


# -- code from the working directory -----------------------------------------------------------------------


def test_the_joblib_launchers_workers_import_no_module_from_the_working_directory(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    (tmp_path / "joblib").mkdir()
    (tmp_path / "joblib" / "__init__.py").write_text(
        f"import os\nopen({str(tmp_path)!r} + '/IMPORTED.' + str(os.getpid()), 'w').write('x')\n"
        "raise ImportError('the planted joblib was imported')\n")
    r = subprocess.run(command("pgrc") + ["-m", "hydra/launcher=joblib", *SMALL, "layers=[]", "seed=0,1",
                                          f"hydra.sweep.dir={tmp_path / 'sweep'}"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("IMPORTED*")) == []
    assert len(list((tmp_path / "sweep").glob("*/results.json"))) == 2
    assert sys.executable  # the children are this interpreter's (command() runs the scripts beside it)
