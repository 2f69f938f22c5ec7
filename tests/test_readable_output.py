"""Tables a person reads whole when the output is a file or a pipe: ``pgrc-plugins > f`` and
``pgrc-compare DIR > f`` print every column, each cell on its lines, none squeezed to a few
characters or dropped (pgrc.commands.tables). pytest's captured output is not a terminal, as a
redirected one is not; COLUMNS is unset, as in a plain shell's pipe."""

from __future__ import annotations

import io
import re
import subprocess

import pytest

from conftest import command, hydra_run


def test_a_table_printed_to_a_file_keeps_its_natural_width(monkeypatch):
    from rich.console import Console
    from rich.table import Table

    from pgrc.commands.tables import WIDE, print_whole

    monkeypatch.delenv("COLUMNS", raising=False)
    doc = "a documentation cell long enough to be squeezed into a narrow column by an 80-column console"
    table = Table()
    for header in ("world", "name", "role", "plugin", "doc"):
        table.add_column(header, overflow="fold")
    table.add_row("synthetic", "aligning_approach", "approach", "synthetic", doc)
    out = io.StringIO()
    console = Console(file=out)
    assert not console.is_terminal and console.width == 80
    print_whole(console, table)
    lines = out.getvalue().splitlines()
    assert any(doc in line for line in lines) and max(map(len, lines)) <= WIDE
    assert console.width == 80  # the console is given back as it was


def test_pgrc_plugins_piped_prints_every_doc_whole(capsys, monkeypatch):
    from pgrc.commands.plugins import main
    from pgrc.plugins import load_registry

    monkeypatch.delenv("COLUMNS", raising=False)
    main([])
    out = capsys.readouterr().out
    registry = load_registry()
    docs = [cls.doc for _, _, cls, _ in registry.behaviors.items() if cls.doc]
    assert docs
    for doc in docs:  # each on one line of the table: its column is not squeezed
        assert any(doc in line for line in out.splitlines()), doc


def test_pgrc_compare_piped_prints_every_column(tmp_path, capsys, monkeypatch):
    from pgrc.commands.compare import main

    small = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2",
             "progress=false", "layers=[]", "seed=0"]
    for algorithm in ("pg", "pgrc"):
        hydra_run(tmp_path / "mr" / f"algorithm={algorithm},seed=0", [f"algorithm={algorithm}"] + small)
    monkeypatch.delenv("COLUMNS", raising=False)
    main([str(tmp_path / "mr")])
    lines = capsys.readouterr().out.splitlines()
    header = " ".join(lines[:6])
    for column in ("configuration", "seeds", "final fitness", "evaluations", "to target", "best", "optimism"):
        assert column in header, column
    for config in ("algorithm=pg", "algorithm=pgrc"):
        (row,) = [line for line in lines if line.startswith(f"│ {config} ")]
        cells = [c.strip() for c in row.strip("│").split("│")]
        assert re.fullmatch(r"\d\.\d{3} ± \d\.\d{3}", cells[2]) and re.fullmatch(r"[+-]\d\.\d{3} ± \d\.\d{3}", cells[6])
    assert "(the target: --target, else 90 % of the best configuration's mean final fitness)" in " ".join(" ".join(lines).split())


@pytest.mark.slow  # the pgrc console script as a subprocess
def test_pgrc_help_and_cfg_show_start_from_as_it_is_typed(tmp_path):
    for flags in (["--help"], ["--cfg", "job", "start.from=reference"]):
        out = subprocess.run(command("pgrc") + flags, cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert "from_" not in out.stdout and re.search(r"(?m)^start:\n  from: (default|reference)$", out.stdout)


def test_algorithm_pgrc_paper_is_named_so_and_is_the_papers_pgrc():
    """A sweep's directories named by ${algorithm.name} keep pgrc_paper's runs apart from pgrc's."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    import pgrc.commands.run
    from pgrc.api import to_run_config
    from pgrc.learning.planning import make_plan
    from pgrc.optimizers.pg_rc import PGRC, PGRCPaper

    _, registry = pgrc.commands.run.register_configs([])
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
        cfg = compose("config", overrides=["algorithm=pgrc_paper", "scenario=synthetic"])
    alg = OmegaConf.to_container(cfg.algorithm)
    assert alg["name"] == "pgrc_paper"
    assert (alg["relevance_rule"], alg["relevance_warmup"], alg["step_rule"]) == ("paper", 0, "fixed")
    plan = make_plan(to_run_config(cfg), registry)
    assert plan.optimizer_cls is PGRCPaper and issubclass(PGRCPaper, PGRC)
    assert PGRCPaper.Options().relevance_rule == "paper" and PGRC.Options().relevance_rule == "evidence"


def test_the_final_summary_shows_start_result_and_gain_per_strategy_and_a_verdict(tmp_path, capsys):
    """The table a person sees at the end (pgrc.runs.progress, in a terminal and as plain lines):
    per strategy its start, its result and the gain, then one line: the best strategy, by how much
    it beats the next, the median gain over the start, and a synthetic world's known optimum."""
    from rich.console import Console

    from pgrc.runs.progress import ProgressSink, verdict

    results = hydra_run(tmp_path / "run", ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2",
                                           "final.repeats=2", "progress=false", "layers=[1]"])
    line = verdict(results)
    fitness = {n: s["fitness"] for n, s in results["strategies"].items()}
    best = results["best"]["strategy"]
    runner = max((f, n) for n, f in fitness.items() if n != best)
    assert line.startswith(f"{best} is best: {fitness[best]:.3f} ({fitness[best] - runner[0]:+.3f} over {runner[1]}); "
                           "learning gained ")
    assert re.search(r"learning gained [+-]\d+ % over the start \(median of 5\); the known optimum is 3\.000: "
                     rf"{best} reaches \d+ % of it$", line)
    sink = ProgressSink(tmp_path, terminal=True)
    sink.run_dir = tmp_path / "run"
    sink.out = Console(file=io.StringIO(), width=80, force_terminal=True, color_system=None)  # the narrowest terminal
    sink._table(results)
    table = sink.out.file.getvalue()
    rows = table.split("result: re-evaluated on fresh seeds")[0].splitlines()
    assert not any("…" in r for r in rows) and max(map(len, rows)) <= 80  # whole, at 80 columns
    header = next(row for row in table.splitlines() if row.lstrip().startswith("strategy"))
    assert header.split() == ["strategy", "behaviors", "start", "result", "gain", "learning"]
    s = results["strategies"][best]
    rel = 100 * s["gain"] / abs(s["start_fitness"])
    (row,) = [r for r in rows if r.lstrip().startswith(f"★ {best} ")]
    assert re.search(rf"{s['start_fitness']:.3f}\s+{s['fitness']:.3f} ± {s['reevaluation']['std']:.3f}\s+"
                     rf"{re.escape(format(s['gain'], '+.3f'))} \({re.escape(format(rel, '+.0f'))} %\)", row)
    assert line in " ".join(table.split())
    sink._plain_summary(results)
    plain = capsys.readouterr().out
    assert f"start {s['start_fitness']:.4f}, gain {s['gain']:+.4f}" in plain and f"{best} is best:" in plain
