"""pgrc-bench, the harness of experiments/: it finds the studies, lists them, turns its options
into each study's own, and says where the studies are missing (fast tier: no study runs)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pgrc.commands.bench import NoStudies, Study, declaration, experiments_dir, main, report, studies

ROOT = Path(__file__).resolve().parents[1]


def test_the_studies_are_found_beside_the_installed_package():
    assert experiments_dir() == ROOT / "experiments"
    found = studies()
    assert "bench_world" in found and "_common" not in found
    assert all(s is not None and s.doc and "\n" not in s.doc for _, s in found.values())


def test_without_a_checkout_the_error_names_the_directory(tmp_path, capsys):
    with pytest.raises(NoStudies, match=str(tmp_path / "experiments")):
        experiments_dir(tmp_path / "pgrc")


def test_list_prints_every_study_with_its_description():
    exe = shutil.which("pgrc-bench", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]]))
    assert exe, "pgrc-bench is not installed (pip install -e .)"
    done = subprocess.run([exe, "--list"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [line.split()[0] for line in lines] == sorted(studies())
    for line, (name, (_, s)) in zip(lines, sorted(studies().items())):
        assert line.endswith(s.doc), line


def test_options_become_the_study_s_own():
    s = Study(doc="d", smoke=["--tiny"], seeds="--fresh", workers="--workers", out="--out", out_file="x.json")
    assert s.arguments(smoke=True, seeds=3, workers=1, out=Path("o"), extra=["a=1"]) == \
        ["--tiny", "--fresh", "3", "--workers", "1", "--out", "o/x.json", "a=1"]
    assert Study(doc="d").arguments(out=Path("o")) == []  # --out then only holds pgrc-bench's copy
    with pytest.raises(ValueError, match="takes no --seeds"):
        Study(doc="d").arguments(seeds=2, name="x")


def test_a_declaration_is_read_without_running_the_study(tmp_path):
    p = tmp_path / "s.py"
    p.write_text('raise SystemExit("not run")\nfrom pgrc.commands.bench import Study\nSTUDY = Study(doc="one", smoke=["-x"])\n')
    assert declaration(p) == Study(doc="one", smoke=["-x"])
    p.write_text('STUDY = Study(doc="one", typo=1)\n')
    with pytest.raises(ValueError, match="no field 'typo'"):
        declaration(p)


def test_an_undeclared_option_is_refused_in_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        main(["landscapes", "--seeds", "2"])
    assert e.value.code == 2 and "landscapes takes no --seeds" in capsys.readouterr().err


def test_a_run_is_recorded_and_reported(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["landscapes"]) == 0
    out, err = capsys.readouterr()
    d = tmp_path / "outputs" / "bench" / "landscapes"
    assert f"its output and the run's record: {d.resolve()} (stdout.txt, run.json)" in err  # where it wrote
    assert (d / "stdout.txt").read_text() == out and "heavy50-far" in out
    rec = json.loads((d / "run.json").read_text())
    assert rec["status"] == 0 and rec["commit"] and rec["machine"]["cpus"] == os.cpu_count()
    md = report("landscapes", d, tmp_path).read_text()
    assert md.startswith("# landscapes") and f"commit {rec['commit']}" in md and "heavy50-far" in md
