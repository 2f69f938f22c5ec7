"""experiments/reproduce_paper.py in its tiny mode: real runs, real rendering, the report written."""

import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # the §5 reproduction: MuJoCo runs and offscreen rendering

ROOT = Path(__file__).resolve().parents[1]


def test_the_reproduction_script_writes_its_report_figures_and_claims(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "experiments"))
    try:
        import reproduce_paper
    finally:
        sys.path.pop(0)
    monkeypatch.chdir(tmp_path)
    # layer 3 only, one experiment per evaluation, the smallest budget that affords one PG iteration
    reproduce_paper.main(["--seeds", "1", "--budget-factor", "1.2", "--learn-layers", "3", "--repeats", "1",
                          "--final-repeats", "1", "--fresh", "1", "--workers", "2", "--algorithms", "pg,pgrc", "--crn-seeds", "1",
                          "--shifted-seeds", "0", "--film", "S4", "--out", str(tmp_path / "docs"), "--runs", str(tmp_path / "runs")])
    md = (tmp_path / "docs" / "paper-reproduction.md").read_text()
    figs = tmp_path / "docs" / "reproduction"
    for name in ("fig3_pg_three_layers.png", "fig4_layer3.png", "fig5_S4.png", "fig5_S4.gif"):
        assert (figs / name).stat().st_size > 1000, name
    assert "| S1 and S4 best under PG | S1, S4 |" in md
    assert "## The starts on the same fresh seeds" in md and "| S4 | reference |" in md
    assert (tmp_path / "runs" / "pg-s0" / "best_params.yaml").is_file()
    assert "| PG | all | **" in md and "PG-RC − PG, final fresh-seed fitness paired by run seed (1 seeds" in md
    assert "What layers 1–2 hand to layer 3" in md and "| PG | S1 | " in md.split("What layers 1–2 hand to layer 3")[1]
    assert "## Common random numbers (PG-RC)" in md and (tmp_path / "runs" / "pgrc-crn-s0" / "results.json").is_file()
    # the filmed kick is the learning's own rollout: the replay scores what the journal recorded
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in md.splitlines() if line.startswith("| ")]
    filmed = [r for r in rows if len(r) == 6 and r[4] in ("True", "False")]
    assert filmed
    for r in filmed:
        assert r[2] == r[3], r  # F recorded == F replayed
