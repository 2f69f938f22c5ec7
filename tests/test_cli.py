"""The command line as a user types it: every config composes, bad inputs fail in one line,
runs and multiruns write their directories, and ``pgrc-compare`` summarizes a sweep.

Commands run as subprocesses of the installed console scripts, from a temporary directory, on the
synthetic scenario with small budgets (most refusals as processes forked from one that imported
the console scripts once, tests/forked.py).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
from importlib import resources
from pathlib import Path

import pytest

from conftest import command

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2", "progress=false"]



def run(args: list[str], cwd: Path, env: dict[str, str] | None = None, script: str = "pgrc",
        timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(command(script) + args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


# -- composition -----------------------------------------------------------------------------------


def config_options() -> list[tuple[str, str]]:
    conf = resources.files("pgrc_conf")
    return sorted((group.name, f.name[:-5]) for group in conf.iterdir() if group.is_dir() and
                  not group.name.startswith("__") for f in group.iterdir() if f.name.endswith(".yaml"))


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose, initialize_config_module
    from omegaconf import OmegaConf

    import pgrc.commands.run
    from pgrc.config import RunConfig, validate

    pgrc.commands.run.register_configs()
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
        cfg = OmegaConf.to_object(hydra_compose("config", overrides=overrides))
    assert isinstance(cfg, RunConfig)
    validate(cfg)
    return cfg


def test_config_groups_have_options():
    groups = {g for g, _ in config_options()}
    assert {"experiment", "strategies", "rerun", "fitness"} <= groups  # algorithm, evaluator, scenario: schemas only


@pytest.mark.slow  # console scripts as subprocesses
@pytest.mark.parametrize("scenario, key, default", [("attack_left", "goal_line", 2.5), ("synthetic", "noise", 0.03)])
def test_scenarios_compose_from_their_options_dataclass_alone(scenario, key, default):
    """No yaml file: scenario=NAME is the schema registered from the scenario's Options."""
    from pgrc.config import section

    s = section(compose([f"scenario={scenario}"]).scenario, "scenario")
    assert s["name"] == scenario and s["options"][key] == default


@pytest.mark.parametrize("group,option", config_options())
def test_every_config_option_composes_and_validates(group, option):
    cfg = compose([f"{group}={option}"])
    if group == "algorithm":  # an option names its optimizer (pgrc_paper: PG-RC with the paper's rule, its own name)
        assert cfg.algorithm.name == option


def test_pgrc_paper_is_pgrc_with_the_papers_relevance_rule():
    ours, paper = compose(["algorithm=pgrc"]).algorithm, compose(["algorithm=pgrc_paper"]).algorithm
    assert (ours.relevance_rule, paper.relevance_rule, paper.relevance_warmup) == ("evidence", "paper", 0)
    assert (ours.step_rule, paper.step_rule) == ("adaptive", "fixed")  # the paper's fixed step η·ε
    assert paper.relevance_threshold == 0.03 and paper.forgetting == 0.8
    ours, paper = dataclasses.asdict(ours), dataclasses.asdict(paper)
    same = {k: v for k, v in ours.items() if k not in ("name", "relevance_rule", "relevance_warmup", "step_rule")}
    assert same == {k: v for k, v in paper.items() if k in same}


def test_primary_config_composes_to_the_demo():
    cfg = compose([])
    assert set(cfg.strategies) == {"S1", "S2", "S3", "S4", "S5"}


# -- user errors: one line, non-zero, no traceback -----------------------------------------------

BAD_HOOK = '''
from pgrc.hookspecs import hookimpl

@hookimpl
def pgrc_register_behaviors(regster):
    pass
'''

DUPLICATE = '''
from pgrc.hookspecs import hookimpl
from pgrc_plugins.synthetic.scenario import SyntheticBehavior


class MyFastApproach(SyntheticBehavior):
    name = "fast_approach"
    role = "approach"
    groups = ("gait",)


@hookimpl
def pgrc_register_behaviors(register):
    register(MyFastApproach)
'''

MISSPELLED_HOOK = '''
from pgrc.hookspecs import hookimpl

@hookimpl
def pgrc_register_behaviour(register):
    pass
'''

ERRORS = {  # id: (arguments, plugin module source or None, words the one line must contain)
    "unknown behavior": (["+strategies.S6=[kik]"], None, ["kik", "known:", "fast_approach"]),
    "unknown strategy set": (["strategies=foo"], None, ["strategies", "foo", "paper"]),
    "unknown algorithm": (["algorithm=foo"], None, ["algorithm", "foo", "pg, pgrc"]),
    "unknown scenario": (["scenario=foo"], None, ["scenario", "foo", "synthetic"]),
    "wrong type": (["algorithm.eta=abc"], None, ["algorithm.eta", "abc", "Float"]),
    "misspelled key": (["algorithm.etta=3"], None, ["algorithm.etta", "eta"]),
    "negative budget": (["budget.factor=-1"], None, ["budget.factor", "-1", "(0, 10000]"]),
    "reversed bounds": (["extra_parameters.kick=[{name:x,low:1,high:0,init:0.5}]"], None,
                        ["'x'", "low=1", "high=0", "low < high"]),
    "hook with a wrong argument": (["plugins=[mymod]"], BAD_HOOK,
                                   ["mymod", "pgrc_register_behaviors", "regster", "register"]),
    "misspelled hook": (["plugins=[mymod]"], MISSPELLED_HOOK,
                        ["mymod", "pgrc_register_behaviour", "pgrc_register_behaviors"]),
    "two plugins, one name": (["plugins=[mymod]"], DUPLICATE,
                              ["fast_approach", "synthetic", "registered twice", "'mymod'"]),
    "missing plugin module": (["plugins=[nosuchmod]"], None, ["nosuchmod", "PYTHONPATH"]),
    "plugin raising at import": (["plugins=[mymod]"], "raise RuntimeError('no robot here')\n",
                                 ["mymod", "RuntimeError", "no robot here"]),
    "plugin with a syntax error": (["plugins=[mymod]"], "def broken(:\n", ["mymod", "syntax error"]),
    "added unknown option": (["+algorithm.bogus=1"], None, ["algorithm.bogus", "valid keys", "eta"]),
    "added unknown engine key": (["+faults.bogus=1"], None, ["faults.bogus", "min_experiments"]),
    "unknown fitness weight": (["+fitness.weights.bogus=1"], None, ["fitness.weights.bogus", "approach"]),
    "option of another optimizer": (["algorithm=pg", "algorithm.relevance_rule=paper"], None,
                                    ["algorithm.relevance_rule", "eta"]),
    "negative seed": (["seed=-1"], None, ["seed", "-1", "[0, 2^63)"]),
    "infinite policies factor": (["algorithm.policies_factor=inf"], None, ["algorithm.policies_factor", "inf"]),
    "huge policies factor": (["algorithm.policies_factor=1e6"], None, ["algorithm.policies_factor", "(0, 100]"]),
    "infinite eta": (["algorithm.eta=inf"], None, ["algorithm.eta", "inf", "[0.01, 100]"]),
    "no centers averaged": (["algorithm.average=0"], None, ["algorithm.average", "0", "[1, 100]"]),
    "infinite evidence threshold": (["algorithm.evidence_threshold=inf"], None, ["algorithm.evidence_threshold"]),
    "negative min experiments": (["faults.min_experiments=-5"], None, ["faults.min_experiments", "-5"]),
    "budget too small to learn": (["budget.factor=1e-6"], None, ["budget.factor", "too small", "needs"]),
    "empty strategies merge": (["strategies={}"], None, ["strategies={}", "~strategies"]),
    "+ on an existing strategy": (["+strategies.S1=[fast_approach]"], None, ["strategies.S1", "already exists"]),
    "cmaes bad sigma": (["algorithm=cmaes", "algorithm.sigma0=-1"], None, ["algorithm.sigma0", "[0.001, 1]"]),
    "unknown sink": (["sinks=[journal,nosuch]"], None, ["sink", "nosuch", "journal"]),
    "run dir under a file": (["hydra.run.dir=FILE/run"], None, ["hydra.run.dir", "is a file"]),
    "hand-over not a bool": (["selection.handover=maybe"], None, ["selection.handover", "maybe", "bool"]),
    "hand-over of one evaluation": (["selection.handover_evaluations=1"], None,
                                    ["selection.handover_evaluations", "1", "[2, 100]"]),
}


@pytest.mark.slow  # console scripts as subprocesses
@pytest.mark.parametrize("case", list(ERRORS), ids=list(ERRORS))
def test_bad_input_fails_with_one_line(case, tmp_path, forked):
    """A plugin module written for the case is on the console script's PYTHONPATH; the other cases
    are forked from one process that imported the console scripts (tests/forked.py)."""
    args, plugin_source, words = ERRORS[case]
    env = dict(os.environ)
    if plugin_source is not None:
        (tmp_path / "mymod.py").write_text(plugin_source)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tmp_path), env.get("PYTHONPATH")]))
    (tmp_path / "FILE").write_text("a regular file")
    args = [a.replace("FILE", str(tmp_path / "FILE")) for a in args]
    if plugin_source is None:
        proc = forked().run("pgrc", SMALL + args, cwd=tmp_path, env=env, timeout=120)
    else:
        proc = run(SMALL + args, tmp_path, env)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("pgrc: error: ")
    for word in words:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"
    assert not list(tmp_path.rglob("evaluations.jsonl"))  # before any experiment: nothing written
    assert not (tmp_path / "outputs").exists()


# -- commands that work ----------------------------------------------------------------------------


@pytest.mark.slow  # console scripts as subprocesses
def test_help_lists_the_config_groups(tmp_path):
    proc = run(["--help"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    for group in ("algorithm: cmaes, nevergrad, optuna, pg, pgrc, pgrc_paper, random", "scenario:", "strategies:", "experiment:", "rerun:"):
        assert group in proc.stdout


@pytest.mark.slow  # console scripts as subprocesses
def test_cfg_job_prints_the_config_without_running(tmp_path):
    proc = run(["--cfg", "job", "algorithm=pg"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "algorithm:\n  name: pg" in proc.stdout
    assert "strategies:" in proc.stdout
    assert not (tmp_path / "outputs").exists()


@pytest.mark.slow  # console scripts as subprocesses
def test_run_from_another_directory_writes_the_run_directory(tmp_path):
    proc = run(SMALL, tmp_path)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = [p.parent for p in (tmp_path / "outputs").rglob("results.json")]
    for name in ("evaluations.jsonl", "iterations.jsonl", "results.json"):
        assert (run_dir / name).stat().st_size > 0, name
    results = json.loads((run_dir / "results.json").read_text())
    assert results["best"]["strategy"] in results["strategies"]


@pytest.mark.slow  # console scripts as subprocesses
def test_strategy_sets_from_the_command_line_and_the_users_config_dir(tmp_path):
    only = run(SMALL + ["~strategies", "+strategies.S6=[fast_approach,gradual_reach,head_straight_kick]",
                        f"hydra.run.dir={tmp_path / 'only'}"], tmp_path)
    assert only.returncode == 0, only.stderr
    assert list(json.loads((tmp_path / "only" / "results.json").read_text())["strategies"]) == ["S6"]

    (tmp_path / "myconf" / "strategies").mkdir(parents=True)
    (tmp_path / "myconf" / "strategies" / "mine.yaml").write_text(
        "S6: [fast_approach, gradual_reach, head_straight_kick]\nS7: [aligning_approach, rotational_carry, lateral_head_kick]\n")
    mine = run(SMALL + ["strategies=mine", "hydra.searchpath=[file://myconf]", f"hydra.run.dir={tmp_path / 'mine'}"],
               tmp_path)
    assert mine.returncode == 0, mine.stderr
    assert list(json.loads((tmp_path / "mine" / "results.json").read_text())["strategies"]) == ["S6", "S7"]


SWEEP = ["-m", "algorithm=pg,pgrc", "seed=0,1"] + SMALL


def best_fitness_by_job(sweep: Path) -> dict[str, float]:
    return {p.parent.name: json.loads(p.read_text())["best"]["fitness"] for p in sweep.rglob("results.json")}


@pytest.fixture(scope="module")
def basic_sweep(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("basic")
    proc = run(SWEEP + [f"hydra.sweep.dir={base / 'multirun'}"], base)
    assert proc.returncode == 0, proc.stderr
    return base / "multirun"


@pytest.mark.slow  # console scripts as subprocesses
def test_multirun_with_the_basic_launcher_writes_one_directory_per_job(basic_sweep):
    jobs = best_fitness_by_job(basic_sweep)
    assert len(jobs) == 4
    assert all(isinstance(f, float) for f in jobs.values())


@pytest.mark.slow  # console scripts as subprocesses
def test_multirun_with_joblib_gives_the_same_results(tmp_path, basic_sweep):
    import hydra_plugins.hydra_joblib_launcher  # noqa: F401  (the [test] extra installs it: no skipping)
    proc = run(SWEEP + ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={tmp_path / 'mr'}"],
               tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert best_fitness_by_job(tmp_path / "mr") == best_fitness_by_job(basic_sweep)
    compare = run([str(tmp_path / "mr")], tmp_path, script="pgrc-compare")
    assert compare.returncode == 0, compare.stderr
    assert "algorithm=pgrc" in compare.stdout


@pytest.mark.slow  # console scripts as subprocesses
def test_compare_prints_a_row_per_configuration_and_writes_the_plot(basic_sweep, tmp_path):
    proc = run([str(basic_sweep)], tmp_path, script="pgrc-compare")
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in proc.stdout.splitlines() if line.startswith("│ algorithm=")]
    assert [r.split()[1] for r in rows] == ["algorithm=pg", "algorithm=pgrc"]
    assert all(r.split("│")[2].strip() == "2" for r in rows)  # two seeds each
    assert "goals of the best" not in proc.stdout  # the synthetic world records no goal
    assert (basic_sweep / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # console scripts as subprocesses
def test_compare_accepts_run_directories(basic_sweep, tmp_path):
    jobs = sorted(str(p.parent) for p in basic_sweep.rglob("results.json"))
    out = tmp_path / "curves.png"
    proc = run(jobs[:2] + ["--target", "1.0", "--output", str(out)], tmp_path, script="pgrc-compare")
    assert proc.returncode == 0, proc.stderr
    assert "target fitness 1" in proc.stdout
    assert out.exists()


@pytest.mark.slow  # console scripts as subprocesses
@pytest.mark.parametrize("make", ["missing", "empty"])
def test_compare_refuses_a_missing_or_empty_directory(make, tmp_path):
    target = tmp_path / "runs"
    if make == "empty":
        target.mkdir()
    proc = run([str(target)], tmp_path, script="pgrc-compare")
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert len(lines) == 1 and str(target) in lines[0]


@pytest.mark.slow  # console scripts as subprocesses
def test_compare_names_jobs_that_left_no_results(basic_sweep, tmp_path):
    sweep = tmp_path / "sweep"
    shutil.copytree(basic_sweep, sweep)
    failed = next(sweep.rglob("results.json")).parent
    (failed / "results.json").unlink()
    proc = run([str(sweep)], tmp_path, script="pgrc-compare")
    assert proc.returncode == 0, proc.stderr
    assert "3 runs, 2 configurations" in proc.stdout
    assert failed.name in proc.stdout.replace("\n", "")


@pytest.mark.slow  # console scripts as subprocesses
def test_plugins_lists_groups_with_bounds_and_refuses_an_unknown_world(tmp_path):
    table = run(["--world", "synthetic"], tmp_path, script="pgrc-plugins")
    assert table.returncode == 0, table.stderr
    assert "period [0.3, 0.8] 0.5" in table.stdout and "fast_approach" in table.stdout
    data = json.loads(run(["--json"], tmp_path, script="pgrc-plugins").stdout)
    assert {"pg", "pgrc"} <= {o["name"] for o in data["optimizers"]}
    assert {"S1", "S2", "S3", "S4", "S5"} <= {s["name"] for s in data["strategies"]}
    bad = run(["--world", "nowhere"], tmp_path, script="pgrc-plugins")
    lines = [line for line in bad.stderr.splitlines() if line.strip()]
    assert bad.returncode != 0 and len(lines) == 1 and "nowhere" in lines[0] and "synthetic" in lines[0]


@pytest.mark.slow  # console scripts as subprocesses
def test_compare_counts_the_goals_of_the_best_strategy_on_the_soccer_world(tmp_path):
    """A real soccer run (layer 1 only, tiny budget): its re-evaluation runs the whole chain, and
    pgrc-compare counts the experiments whose summary says goal, per seed."""
    run_dir = tmp_path / "soccer"
    proc = run(["layers=[1]", "budget.factor=1", "final.repeats=2", "repeats=1", "rerun=off",
                "evaluator=serial", "progress=False", f"hydra.run.dir={run_dir}"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    results = json.loads((run_dir / "results.json").read_text())
    best = results["strategies"][results["best"]["strategy"]]["reevaluation"]["experiments"]
    goals = sum(bool(e["summary"]["goal"]) for e in best)
    wide = {**os.environ, "COLUMNS": "160"}  # one line per row
    compare = run([str(run_dir)], tmp_path, env=wide, script="pgrc-compare")
    assert compare.returncode == 0, compare.stderr
    assert "goals of the best" in compare.stdout
    assert f"{goals}/2 ({goals / 2:.0%})" in compare.stdout
