"""``pgrc-compare`` reads run directories it cannot trust: broken or partial runs are skipped with
one line each, runs that did not end ``ok`` are flagged, and optimism is shown when recorded.

Runs are real synthetic runs composed by Hydra from conf/ (in process, tiny budgets); broken
directories are real runs' files truncated or replaced, as a crash or a hand edit leaves them.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from pgrc.commands.compare import main

from conftest import hydra_run

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2",
         "progress=false"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """algorithm=pg,pgrc × seed=0,1, laid out as a Hydra multirun."""
    root = tmp_path_factory.mktemp("compare") / "multirun"
    for algorithm in ("pg", "pgrc"):
        for seed in (0, 1):
            hydra_run(root / f"algorithm={algorithm},seed={seed}", [f"algorithm={algorithm}", f"seed={seed}"] + SMALL)
    return root


def compare_lines(capsys, monkeypatch, *args: str) -> tuple[list[str], list[str]]:
    monkeypatch.setenv("COLUMNS", "240")  # one table row per line
    main([*map(str, args)])
    out, err = capsys.readouterr()
    return out.splitlines(), [line for line in err.splitlines() if line.strip()]


def seeds_cell(lines: list[str], config: str) -> str:
    (row,) = [line for line in lines if line.startswith(f"│ {config} ") or line.startswith(f"│ {config}  ")]
    return row.split("│")[2].strip()


def test_broken_and_partial_runs_are_skipped_with_one_line_each(sweep, tmp_path, capsys, monkeypatch):
    runs = tmp_path / "multirun"
    shutil.copytree(sweep, runs)
    truncated, listed, hollow = (runs / "algorithm=pg,seed=1", runs / "algorithm=pgrc,seed=0",
                                 runs / "algorithm=pgrc,seed=1")
    text = (truncated / "results.json").read_text()
    (truncated / "results.json").write_text(text[: len(text) // 2])  # a write cut short
    (listed / "results.json").write_text(json.dumps([json.loads((listed / "results.json").read_text())]))
    (hollow / "results.json").write_text(json.dumps({"seed": 1}))

    out, err = compare_lines(capsys, monkeypatch, runs)
    assert err == []
    assert "1 runs, 1 configurations" in "\n".join(out)
    assert seeds_cell(out, "algorithm=pg") == "1"
    skipped = [line for line in out if line.startswith("skipped ")]
    assert len(skipped) == 3
    assert any(str(truncated) in s and "not valid JSON" in s for s in skipped)
    assert any(str(listed) in s and "holds a JSON object, got a list" in s for s in skipped)
    assert any(str(hollow) in s and "not a pgrc results.json (missing" in s for s in skipped)


def test_a_torn_last_journal_line_is_left_out_quietly(sweep, tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"
    shutil.copytree(sweep / "algorithm=pg,seed=0", run)
    with (run / "evaluations.jsonl").open("a") as f:
        f.write('{"index": 10')  # a line cut short, as a kill -9 leaves it
    out, err = compare_lines(capsys, monkeypatch, run)
    assert err == [] and not any(line.startswith("note: ") for line in out)


def test_a_line_added_to_the_journal_by_hand_is_refused_naming_it(sweep, tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"
    shutil.copytree(sweep / "algorithm=pg,seed=0", run)
    lines = (run / "evaluations.jsonl").read_text().count("\n")
    with (run / "evaluations.jsonl").open("a") as f:
        f.write('{"index": 10, "fitness": 9.0}\n')
    with pytest.raises(SystemExit) as stop:
        compare_lines(capsys, monkeypatch, run)
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(err) == 1
    assert f"evaluations.jsonl line {lines + 1} carries no digest" in err[0]


def test_a_stopped_run_is_left_out_with_a_line_or_counted_flagged(sweep, tmp_path, capsys, monkeypatch):
    monkeypatch.syspath_prepend(str(Path(__file__).parent / "plugins"))  # raising_kick: a kick that always raises
    runs = tmp_path / "multirun"
    shutil.copytree(sweep, runs)
    stopped = runs / "algorithm=pg,seed=2"
    results = hydra_run(stopped, ["algorithm=pg", "seed=2", "plugins=[raising_kick]", "~strategies",
                                  "+strategies.X=[fast_approach,gradual_reach,raising_kick]",
                                  "faults.max_failure_rate=0.05"] + SMALL)
    assert results["status"] == "stopped"  # a real run, stopped by its faults

    out, err = compare_lines(capsys, monkeypatch, runs)
    assert err == [] and seeds_cell(out, "algorithm=pg") == "2"
    (line,) = [line for line in out if str(stopped) in line]
    assert line.startswith("not counted") and "status 'stopped'" in line and "max_failure_rate" in line

    out, err = compare_lines(capsys, monkeypatch, runs, "--include-stopped")
    (row,) = [line for line in out if "plugins=[raising_kick]" in line]  # its own configuration
    assert row.split("│")[2].strip() == "1 (1 stopped)"
    assert any(line.startswith("counted, flagged") and str(stopped) in line for line in out)

    with pytest.raises(SystemExit) as exit_:
        main([str(stopped)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert exit_.value.code == 2 and len(err) == 1 and "status 'stopped'" in err[0]


@pytest.mark.parametrize("content", ["[1, 2, 3]", '{"seed": 1}', '{"best": {"fitness": 1.0', "null"])
def test_a_single_unusable_results_json_is_one_line_and_exit_2(content, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.json").write_text(content)
    for arg in (run, run / "results.json"):
        with pytest.raises(SystemExit) as exit_:
            main([str(arg)])
        err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        assert exit_.value.code == 2
        assert len(err) == 1 and err[0].startswith("pgrc-compare: error: ") and str(run) in err[0]


def test_optimism_and_worse_than_start_columns_when_the_strategies_carry_them(sweep, tmp_path, capsys, monkeypatch):
    """``optimism`` = learning fitness − fresh-seed fitness of the returned point; ``start_fitness``
    = the start point's fresh-seed fitness, measured here by a run that learns nothing
    (``layers=[]``) with the same seed. Runs that already record them are read as they are."""
    runs = tmp_path / "multirun"
    shutil.copytree(sweep, runs)
    optimism, worse, total, starts = {}, {}, 0, {}
    for run in sorted(runs.iterdir()):
        results = json.loads((run / "results.json").read_text())
        seed = results["seed"]
        if seed not in starts:  # the start points and fresh seeds depend on the seed alone
            starts[seed] = hydra_run(tmp_path / "start" / str(seed), [f"seed={seed}", "layers=[]"] + SMALL)
        start = starts[seed]
        for name, entry in results["strategies"].items():
            entry.setdefault("optimism", entry["learning_fitness"] - entry["fitness"])
            entry.setdefault("start_fitness", start["strategies"][name]["fitness"])
            total += 1
            if entry["fitness"] < entry["start_fitness"]:
                worse.setdefault(run.name.split(",")[0], []).append(name)
        config = run.name.split(",")[0]
        optimism.setdefault(config, []).append(results["strategies"][results["best"]["strategy"]]["optimism"])
        (run / "results.json").write_text(json.dumps(results))

    out, err = compare_lines(capsys, monkeypatch, runs)
    assert err == []
    header = "\n".join(out[:8])
    assert "optimism" in header and "worse than" in header
    for config, values in optimism.items():
        (row,) = [line for line in out if line.startswith(f"│ {config} ")]
        cells = [c.strip() for c in row.split("│")[1:-1]]
        mean = sum(values) / len(values)
        assert cells[-2].startswith(f"{mean:+.3f} ± ")
        names = worse.get(config, [])
        assert cells[-1].startswith(f"{len(names)}/10")
        for name in set(names):
            assert name in cells[-1]
