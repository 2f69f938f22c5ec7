"""A run directory and the working directory are data: nothing in them is imported, no link in them
is written through, and an edited journal is refused (docs/resume.md, "What pgrc trusts").

Each test builds the hostile directory a user could be handed — a ``pgrc/`` package beside the
command, a journal that is a link to a file outside the run, a journal edited by hand, a run.json
with an interpolation — and runs the real commands on it.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from conftest import command, hydra_run

from pgrc.runs.records import scrub

SMALL = ["scenario=synthetic", "rerun=off", "budget.factor=2", "final.repeats=1", "progress=false"]


def planted_package(where: Path) -> Path:
    """A ``pgrc/`` package in ``where`` that leaves a mark when anything imports it."""
    mark = where / "IMPORTED"
    (where / "pgrc").mkdir(parents=True)
    (where / "pgrc" / "__init__.py").write_text(
        f"import os\nopen({str(mark)!r} + '.' + str(os.getpid()), 'w').write('imported')\n"
        "raise ImportError('the planted pgrc was imported')\n")
    return mark


def marks(where: Path) -> list[str]:
    return sorted(p.name for p in where.glob("IMPORTED*"))


def run_pgrc(cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    return subprocess.run(command("pgrc") + list(args), cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_process_workers_never_import_a_pgrc_package_from_the_working_directory(tmp_path):
    mark = planted_package(tmp_path)
    proc = run_pgrc(tmp_path, *SMALL, "evaluator=process", "evaluator.workers=2", f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 0, proc.stderr
    assert marks(tmp_path) == [], f"{mark}: imported by {marks(tmp_path)}"
    assert json.loads((tmp_path / "run" / "results.json").read_text())["status"] == "ok"


@pytest.mark.slow
def test_ray_actors_never_import_a_pgrc_package_from_the_working_directory(tmp_path):
    planted_package(tmp_path)
    proc = run_pgrc(tmp_path, *SMALL, "evaluator=ray", "evaluator.address=local", "evaluator.num_cpus=2",
                    "evaluator.workers=2", f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 0, proc.stderr
    assert marks(tmp_path) == []
    assert json.loads((tmp_path / "run" / "results.json").read_text())["status"] == "ok"


# -- a run directory from someone else -------------------------------------------------------------


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("trust") / "run"
    hydra_run(run, SMALL)
    return run


def unfinished(finished: Path, tmp_path: Path) -> Path:
    """The finished run as a kill -9 halfway leaves it: half its journal, no results.json."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(finished, run)
    for name in ("evaluations.jsonl", "iterations.jsonl"):
        lines = (run / name).read_text().splitlines(keepends=True)
        (run / name).write_text("".join(lines[: len(lines) // 2]))
    (run / "results.json").unlink()
    return run


def resume(capsys, run: Path) -> tuple[int, list[str]]:
    from pgrc.commands.resume import main

    with pytest.raises(SystemExit) as stop:
        main([str(run), "progress=false"])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    return stop.value.code, err


def scrubbed(records: list[dict]) -> list[dict]:
    """Records without what a second run cannot repeat: wall-clock times."""
    return [scrub(r, ("wall_time",)) for r in records]


def test_a_resumed_run_continues_the_journals_chain(finished, tmp_path, capsys):
    from pgrc.runs.journal import read_chain

    run = unfinished(finished, tmp_path)
    code, _ = resume(capsys, run)
    assert code == 0
    for name in ("evaluations.jsonl", "iterations.jsonl"):
        resumed, _, digest = read_chain(run / name)  # one unbroken chain across the two parts
        assert scrubbed(resumed) == scrubbed(read_chain(finished / name)[0])
        held = json.loads((run / "results.json").read_text())["journal"][name]
        assert held == {"lines": len(resumed), "digest": digest}


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_resume_writes_nothing_through_a_link_to_a_file_outside_the_run(finished, tmp_path, capsys, link):
    run = unfinished(finished, tmp_path)
    outside = tmp_path / "outside.jsonl"
    (run / "evaluations.jsonl").rename(outside)
    before = outside.read_bytes()
    (os.symlink if link == "symlink" else os.link)(outside, run / "evaluations.jsonl")
    code, err = resume(capsys, run)
    assert code == 2 and len(err) == 1, err
    assert "evaluations.jsonl" in err[0] and ("symbolic link" in err[0] or "hard link" in err[0])
    assert outside.read_bytes() == before
    assert not (run / "results.json").exists()


def test_the_journal_sink_never_opens_a_link(tmp_path):
    from pgrc.runs.runfiles import RunDirError, open_text, write_atomic

    target = tmp_path / "target"
    target.write_text("keep")
    (tmp_path / "link").symlink_to(target)
    with pytest.raises(RunDirError, match="symbolic link"):
        open_text(tmp_path / "link", "a")
    (tmp_path / "results.json.tmp").symlink_to(target)  # a planted temporary file
    write_atomic(tmp_path / "results.json", "{}")
    assert target.read_text() == "keep" and (tmp_path / "results.json").read_text() == "{}"


def edit_line(path: Path, number: int, edit) -> None:
    lines = path.read_text().splitlines(keepends=True)
    record = json.loads(lines[number - 1])
    edit(record)
    lines[number - 1] = json.dumps(record) + "\n"
    path.write_text("".join(lines))


def test_a_journal_edited_by_hand_is_refused_by_resume_naming_the_first_bad_line(finished, tmp_path, capsys):
    run = unfinished(finished, tmp_path)
    edit_line(run / "evaluations.jsonl", 3, lambda r: r.update(fitness=r["fitness"] + 0.01))
    code, err = resume(capsys, run)
    assert code == 2 and len(err) == 1, err
    assert "evaluations.jsonl line 3 does not match its digest" in err[0]
    assert not (run / "results.json").exists()


def test_removed_or_reordered_journal_lines_are_refused(finished, tmp_path, capsys):
    run = unfinished(finished, tmp_path)
    lines = (run / "iterations.jsonl").read_text().splitlines(keepends=True)
    (run / "iterations.jsonl").write_text("".join([lines[1], lines[0], *lines[2:]]))
    code, err = resume(capsys, run)
    assert code == 2 and len(err) == 1 and "iterations.jsonl line 1 does not match its digest" in err[0]


def test_compare_and_replay_refuse_an_edited_journal(finished, tmp_path, capsys):
    import shutil

    from pgrc.commands.compare import main as compare_main
    from pgrc_plugins.rerun.replay import main as replay_main

    run = tmp_path / "run"
    shutil.copytree(finished, run)
    edit_line(run / "evaluations.jsonl", 5, lambda r: r.update(fitness=0.99))
    for main in (compare_main, replay_main):
        with pytest.raises(SystemExit) as stop:
            main([str(run)])
        err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        assert stop.value.code == 2 and len(err) == 1, err
        assert "evaluations.jsonl line 5 does not match its digest" in err[0]


def test_a_journal_cut_after_the_run_ended_is_refused_against_results_json(finished, tmp_path, capsys):
    import shutil

    from pgrc.commands.compare import main as compare_main

    run = tmp_path / "run"
    shutil.copytree(finished, run)
    lines = (run / "evaluations.jsonl").read_text().splitlines(keepends=True)
    (run / "evaluations.jsonl").write_text("".join(lines[:-3]))  # a valid prefix, but not the run's journal
    with pytest.raises(SystemExit) as stop:
        compare_main([str(run)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert stop.value.code == 2 and len(err) == 1 and "results.json says the run wrote" in err[0], err


def test_run_json_is_read_as_data_and_an_interpolation_in_it_is_refused(finished, tmp_path, capsys, monkeypatch):
    run = unfinished(finished, tmp_path)
    snapshot = json.loads((run / "run.json").read_text())
    snapshot["config"]["scenario"]["options"]["instance"] = "${oc.env:HOME}"
    (run / "run.json").write_text(json.dumps(snapshot))
    code, err = resume(capsys, run)
    assert code == 2 and len(err) == 1, err
    assert "scenario.options.instance='${oc.env:HOME}' is an interpolation" in err[0]
    assert os.environ["HOME"] not in err[0]


def test_resume_says_which_plugin_modules_and_cluster_a_run_file_names_before_using_them(finished, tmp_path, capsys):
    from pgrc.runs.resume import load_config, trusted_names

    run = unfinished(finished, tmp_path)
    snapshot = json.loads((run / "run.json").read_text())
    snapshot["config"]["plugins"] = ["some_module"]
    snapshot["config"]["evaluator"] = {"name": "ray", "address": "10.0.0.1:6379"}
    (run / "run.json").write_text(json.dumps(snapshot))
    lines = trusted_names(load_config(run))
    assert len(lines) == 2 and "some_module" in lines[0] and "10.0.0.1:6379" in lines[1]
    code, err = resume(capsys, run)  # the module does not exist: said first, then the error
    assert code == 2 and "names plugin modules some_module" in err[0]
