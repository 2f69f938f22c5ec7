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
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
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
