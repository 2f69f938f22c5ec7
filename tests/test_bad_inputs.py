"""Every bad input is refused in one line, with exit code 2, before anything is written.

Each case runs the console script as a user types it (``pgrc`` on the synthetic world with a small
budget and a fixed ``hydra.run.dir``; ``pgrc-resume`` on a run directory whose files were changed)
and checks: exit code 2, exactly one line on stderr (``pgrc: error: ...`` naming the key or file,
the bad value and what is valid), no traceback, and that the run directory was not created (for
``pgrc-resume``: that no file of the run changed). Each command is a process of its own, forked
from one that imported the console scripts once (tests/forked.py: a refused command is mostly
Python's start-up otherwise); the cases of ``AS_INSTALLED`` run the installed console scripts.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import command

pytestmark = pytest.mark.slow  # console scripts as subprocesses

SMALL = ["scenario=synthetic", "evaluator=serial", "rerun=off", "budget.factor=2", "final.repeats=2", "progress=false"]
SOCCER = ["layers=[]", "final.repeats=1", "repeats=1", "rerun=off", "evaluator=serial", "progress=false"]


PLUGINS = str(Path(__file__).parent / "plugins")  # test plugins: plugins=[mute_kick], --plugin typo_strategy


def run(script: str, args: list[str], cwd: Path, timeout: float = 120, scripts=None) -> subprocess.CompletedProcess:
    """``script ARGS`` in ``cwd``: forked by ``scripts`` (the fixture), else the installed console script."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [PLUGINS, os.environ.get("PYTHONPATH")]))}
    if scripts is not None:
        return scripts.run(script, args, cwd=cwd, env=env, timeout=timeout)
    return subprocess.run(command(script) + args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def scripts(forked):
    """The console scripts, forked, with the test plugins on their PYTHONPATH."""
    return forked(PLUGINS)


#: cases run as the installed console scripts (the others: forked, see the module's doc)
AS_INSTALLED = {"start.set outside the window", "run dir where nothing can be created",
                "a bad value among a sweep's values", "run.json of a later format"}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """RUNS/syn: a finished synthetic run; RUNS/soccer: a finished soccer run (start points only);
    and broken copies of the synthetic one."""
    base = tmp_path_factory.mktemp("runs")
    for name, args in (("syn", SMALL), ("soccer", SOCCER)):
        proc = run("pgrc", args + [f"hydra.run.dir={base / name}"], base)
        assert proc.returncode == 0, proc.stderr
    syn = base / "syn"

    def copy(name: str, results: str | None) -> Path:
        d = base / name
        shutil.copytree(syn, d)
        (d / "best_params.yaml").unlink()
        if results is None:
            (d / "results.json").unlink()
        else:
            (d / "results.json").write_text(results)
        return d

    full = json.loads((syn / "results.json").read_text())
    copy("truncated", (syn / "results.json").read_text()[:100])
    copy("foreign", json.dumps({"hello": "world"}))
    copy("list", json.dumps([1, 2, 3]))
    from pgrc.runs.journal import sealed  # its digest recomputed (it has no key): what start.from checks beyond it

    copy("strategies_list", json.dumps(sealed({**full, "strategies": list(full["strategies"])})))
    copy("unfinished", None)
    (base / "regular").write_text("a regular file\n")
    (base / "broken_best_params.yaml").write_text("strategies: {S1: [1,\n  bad: ::\n")
    return base


#: id: (arguments after SMALL, words the one line must contain); RUNS is the fixture's directory
PGRC = {
    # start.from
    "start from a missing directory": (["start.from=RUNS/nope"], ["start.from=", "nope", "no such file", "RUN_DIR"]),
    "start from a strategy the run lacks": (["start.from=RUNS/syn:S9"], ["S9", "its strategies: S1"]),
    "start from a truncated results.json": (["start.from=RUNS/truncated"], ["truncated", "not valid JSON"]),
    "start from a foreign results.json": (["start.from=RUNS/foreign"], ["foreign", "not a pgrc results.json"]),
    "start from a results.json that is a list": (["start.from=RUNS/list"], ["list", "not a pgrc results.json"]),
    "start from strategies that are a list": (["start.from=RUNS/strategies_list"], ["not a pgrc results.json"]),
    "start from a regular file": (["start.from=RUNS/regular"], ["regular", "not a run directory"]),
    "start from an unfinished run": (["start.from=RUNS/unfinished"], ["unfinished", "has not finished", "pgrc-resume"]),
    "start from a broken best_params.yaml": (["start.from=RUNS/broken_best_params.yaml"],
                                             ["broken_best_params.yaml", "not valid YAML", "line 2"]),
    "start from a soccer run in synthetic": (["start.from=RUNS/soccer"], ["start.from=", "outside its bounds",
                                                                          "scenario: attack_left"]),
    "start from a synthetic run in soccer": (["scenario=attack_left", "start.from=RUNS/syn"],
                                             ["outside its bounds", "scenario: synthetic"]),
    "start from reference in synthetic": (["start.from=reference"], ["reference", "unknown start", "default"]),
    "start from an unknown name": (["start.from=bogus"], ["bogus", "unknown start", "RUN_DIR"]),
    # start.set
    "start.set outside the window": (["start.set.gait.period=5"], ["start.set.gait.period=5", "[0.3, 0.8]"]),
    "start.set unknown parameter": (["start.set.gait.bogus=1"], ["start.set.gait.bogus", "gait.period"]),
    "start.set unknown group": (["start.set.bogus.x=1"], ["start.set.bogus.x", "control, gait, kick"]),
    "start.set nan": (["start.set.gait.period=nan"], ["start.set.gait.period=nan", "finite"]),
    "start.set a string": (["start.set.gait.period=abc"], ["start.set.gait.period='abc'", "a number"]),
    "start.set a list": (["start.set.gait.period=[1,2]"], ["start.set.gait.period=[1, 2]", "a number"]),
    # sinks
    "no sinks": (["sinks=[]"], ["sinks=[]", "journal is required"]),
    "no journal": (["sinks=[plots]"], ["sinks=[plots]", "journal is required"]),
    "a sink twice": (["sinks=[journal,journal,plots]"], ["journal", "listed twice"]),
    "options of a sink not built": (["+sink_options.nosuch.x=1"], ["sink_options.nosuch", "no sink 'nosuch'"]),
    "options of the journal": (["+sink_options.journal.bogus=1"], ["sink_options.journal.bogus", "no options"]),
    "options of the journal without +": (["sink_options.journal.bogus=1"], ["sink_options.journal.bogus", "no options"]),
    # engine keys
    "a number for a bool": (["common_random_numbers=2"], ["common_random_numbers=2", "true or false"]),
    "a number for a bool of a section": (["selection.handover=1"], ["selection.handover=1", "true or false"]),
    "race evaluations beyond the reserve": (["selection.evaluations=100"],
                                            ["selection.evaluations=100", "too many", "selection.max_share"]),
    # the options of exact relevance, the adaptive step and the race's budget
    "an unknown step rule": (["algorithm.step_rule=bogus"], ["algorithm.step_rule='bogus'", "fixed, adaptive"]),
    "a step multiplier of 0": (["algorithm.step_min=0"], ["algorithm.step_min=0.0", "[0.01, 1]"]),
    "a largest step below the smallest": (["algorithm.step_max=0.1"], ["algorithm.step_max=0.1", "step_min=0.5"]),
    "a nan step": (["algorithm.step_max=nan"], ["algorithm.step_max=nan"]),
    "probes beyond half the budget": (["algorithm.inert_share=2"], ["algorithm.inert_share=2.0", "(0, 0.5]"]),
    "a number for relevance_inert": (["algorithm.relevance_inert=2"], ["algorithm.relevance_inert=2", "true or false"]),
    "a word for relevance_unread": (["algorithm.relevance_unread=maybe"], ["algorithm.relevance_unread", "bool"]),
    "a word for relevance_transfer": (["algorithm.relevance_transfer=yes"], ["algorithm.relevance_transfer=yes"]),
    "a race budget of 0": (["selection.budget=0"], ["selection.budget=0", "integer ≥ 2"]),
    "a fractional race budget": (["selection.budget=1.5"], ["selection.budget", "1.5"]),
    "a number for selection.reuse": (["selection.reuse=2"], ["selection.reuse=2", "true or false"]),
    "a step rule for CMA-ES": (["algorithm=cmaes", "algorithm.step_rule=adaptive"],
                               ["algorithm.step_rule", "valid keys of algorithm"]),
    # degenerate values that ran (a constant fitness, a step lost in rounding, waits that overflow mid-run)
    "every fitness weight 0": (["fitness.weights.approach=0", "fitness.weights.control=0", "fitness.weights.kick=0"],
                               ["fitness.weights", "layer 1", "approach=0", "constant"]),
    "the weights of a learned layer 0": (["fitness.weights.approach=0"], ["fitness.weights", "layer 1", "constant"]),
    "a weight that underflows": (["fitness.weights.kick=1e-300"], ["fitness.weights.kick=1e-300", "[1e-6, 1e6]"]),
    "a perturbation lost in rounding": (["algorithm.eps=1e-300"], ["algorithm.eps=1e-300", "[0.001, 1]"]),
    "a step of nothing": (["algorithm.eta=1e-300"], ["algorithm.eta=1e-300", "[0.01, 100]"]),
    "a CMA-ES step of nothing": (["algorithm=cmaes", "algorithm.sigma0=1e-300"], ["algorithm.sigma0", "[0.001, 1]"]),
    "a CMA-ES tolerance that stops at once": (["algorithm=cmaes", "algorithm.tolfun=1e300"],
                                              ["algorithm.tolfun=1e+300", "[0, 1]"]),
    "a random search radius of nothing": (["algorithm=random", "algorithm.radius=1e-300"], ["algorithm.radius"]),
    "a time limit the waits overflow": (["evaluator.timeout_s=2.2e6"], ["evaluator.timeout_s=2200000.0", "[1, 1000000]"]),
    "a time limit that kills every experiment": (["evaluator=process", "evaluator.timeout_s=1e-6"],
                                                 ["evaluator.timeout_s=1e-06", "[1, 1000000]"]),
    "a bridge poll the sleep overflows": (["evaluator=manual", "evaluator.poll_s=1e300"],
                                          ["evaluator.poll_s=1e+300", "[0.01, 3600]"]),
    "a progress line every half second": (["sink_options.progress.every=0.5"],
                                          ["sink_options.progress.every=0.5", "[1, 86400]"]),
    # Ray
    "ray client address nothing answers": (["evaluator=ray", "evaluator.address=ray://127.0.0.1:1"],
                                           ["evaluator.address=ray://127.0.0.1:1", "cannot reach", "local"]),
    "ray address that does not resolve": (["evaluator=ray", "evaluator.address=bogus.invalid:6379",
                                           "evaluator.start_timeout_s=20"], ["bogus.invalid:6379", "cannot reach"]),
    "ray address that does not parse": (["evaluator=ray", "evaluator.address=host:port"],
                                        ["evaluator.address='host:port'", "host:port or ray://host:port"]),
    "ray infinite cpus per worker": (["evaluator=ray", "evaluator.cpus_per_worker=inf"],
                                     ["evaluator.cpus_per_worker=inf", "finite"]),
    # plugins and worlds
    "a keyframe window outside the servo range": (
        ["scenario=attack_left", "extra_parameters.kick=[{name:k4_fl_j1,low:0,high:2.618,init:1}]"],
        ["kick.k4_fl_j1", "150°", "servo range of FL_J1", "130°"]),
    "a kick that forgets its report": (
        ["scenario=attack_left", "plugins=[mute_kick]", "~strategies",
         "+strategies.S6=[fast_approach,rotational_carry,half_kick]"],
        ["strategies.S6", "half_kick", "lack kick_progress", "KickReport"]),
    "a strategy with an unknown behavior": (["plugins=[typo_strategy]", "strategies=S9"],
                                            ["strategies.S9", "rotational_cary", "rotational_carry"]),
    "deleting the fitness weights": (["~fitness.weights"], ["~fitness.weights", "cannot be deleted",
                                                           "fitness.weights.TERM=0"]),
    # Hydra's keys
    "run dir where nothing can be created": (["hydra.run.dir=/proc/pgrc-run"], ["hydra.run.dir=/proc/pgrc-run",
                                                                                "cannot create"]),
    "search path that does not exist": (["hydra.searchpath=[file:///nonexistent/pgrc-conf]"],
                                        ["hydra.searchpath", "/nonexistent/pgrc-conf", "not available"]),
}


def one_line(proc: subprocess.CompletedProcess, prefix: str) -> str:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


@pytest.mark.parametrize("case", list(PGRC), ids=list(PGRC))
def test_a_bad_input_is_refused_in_one_line_before_the_run_directory_exists(case, runs, tmp_path, scripts):
    args, words = PGRC[case]
    args = [a.replace("RUNS", str(runs)) for a in args]
    run_dir = tmp_path / "run"
    if not any(a.startswith("hydra.run.dir=") for a in args):
        args.append(f"hydra.run.dir={run_dir}")
    line = one_line(run("pgrc", SMALL + args, tmp_path, scripts=None if case in AS_INSTALLED else scripts),
                    "pgrc: error: ")
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert not run_dir.exists() and not (tmp_path / "outputs").exists()


MULTIRUN = {  # id: (sweep overrides, words the one line must contain)
    "a bad group option in the second value": (["seed=0,1", "algorithm=pg,pgrcc"], ["pgrcc", "known:"]),
    "a bad value among a sweep's values": (["seed=0,1", "algorithm.eta=2,-1"], ["algorithm.eta=-1", "[0.01, 100]"]),
    "a bad value in a range": (["seed=range(-1,2)"], ["seed"]),
    "a bad fixed value of a sweep": (["seed=0,1", "common_random_numbers=2"], ["common_random_numbers=2"]),
}


@pytest.mark.parametrize("case", list(MULTIRUN), ids=list(MULTIRUN))
def test_a_bad_input_of_a_multirun_is_refused_before_the_sweep_directory_exists(case, tmp_path, scripts):
    """Every value a sweep lists is checked (each swept key's values in turn), before Hydra
    creates the sweep's directory or starts a job."""
    args, words = MULTIRUN[case]
    sweep = tmp_path / "mr"
    line = one_line(run("pgrc", ["-m", *args, f"hydra.sweep.dir={sweep}"] + SMALL, tmp_path,
                        scripts=None if case in AS_INSTALLED else scripts), "pgrc: error: ")
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert not sweep.exists() and not (tmp_path / "multirun").exists()


def test_a_sweep_whose_job_names_would_be_too_long_names_its_jobs_by_number(tmp_path, scripts):
    """Hydra names a job's directory by its overrides; past the file system's 255 bytes the
    sweep falls back to job numbers (each job's overrides stay in .hydra/overrides.yaml)."""
    strategies = [f"+strategies.S{i}=[fast_approach,rotational_carry,head_straight_kick]" for i in range(6, 12)]
    once = ["final.repeats=1"]  # the jobs' names are the point, not their final evaluations
    proc = run("pgrc", ["-m", "seed=0,1", "layers=[]", f"hydra.sweep.dir={tmp_path / 'mr'}"] + SMALL + strategies + once,
               tmp_path, scripts=scripts)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "mr").iterdir() if p.is_dir()) == ["0", "1"]
    short = run("pgrc", ["-m", "seed=0,1", "layers=[]", f"hydra.sweep.dir={tmp_path / 'short'}"] + SMALL + once,
                tmp_path, scripts=scripts)
    assert short.returncode == 0, short.stderr
    assert all("seed=" in p.name for p in (tmp_path / "short").iterdir() if p.is_dir())


def test_a_new_world_inherits_no_other_worlds_defaults(tmp_path, scripts):
    """A world's fitness weights and extra parameters come with its scenario (Scenario.defaults):
    a plugin's world runs without deleting the soccer world's keys one by one."""
    d = tmp_path / "run"
    proc = run("pgrc", SMALL + ["plugins=[tiny_world]", "scenario=tiny", "strategies=T1", f"hydra.run.dir={d}"],
               tmp_path, scripts=scripts)
    assert proc.returncode == 0, proc.stderr
    config = json.loads((d / "results.json").read_text())["config"]
    assert config["fitness"]["weights"] == {} and config["extra_parameters"] == {}
    import yaml

    soccer = yaml.safe_load(run("pgrc", ["--cfg", "job"], tmp_path, scripts=scripts).stdout)  # attack_left's defaults
    assert soccer["fitness"]["weights"] == {"approach": 1.0, "control": 1.0, "kick": 1.0}
    assert [p["name"] for p in soccer["extra_parameters"]["kick"]] == ["unused"]


def test_pgrc_plugins_refuses_a_strategy_with_an_unknown_behavior_as_pgrc_does(tmp_path):
    line = one_line(run("pgrc-plugins", ["--plugin", "typo_strategy"], tmp_path), "pgrc-plugins: error: ")
    assert "'S9'" in line and "typo_strategy" in line and "'rotational_cary'" in line and "rotational_carry" in line


# -- pgrc-resume -----------------------------------------------------------------------------------


def _edit_run_json(change):
    def make(d: Path) -> None:
        body = json.loads((d / "run.json").read_text())
        change(body)
        (d / "run.json").write_text(json.dumps(body))
    return make


RESUME = {  # id: (how the unfinished run is changed, words the one line must contain)
    "run.json of a later format": (_edit_run_json(lambda b: b.update(format=99)), ["run.json", "format 99"]),
    "run made by a newer pgrc": (_edit_run_json(lambda b: b["provenance"]["versions"].update(pgrc="9.9.9")),
                                 ["9.9.9", "newer"]),
    "unknown key of a plugin section": (_edit_run_json(lambda b: b["config"]["algorithm"].update(bogus=1)),
                                        ["algorithm.bogus", "valid keys"]),
    "unknown engine key": (_edit_run_json(lambda b: b["config"].update(bogus=1)), ["bogus"]),
    "no workers": (_edit_run_json(lambda b: b["config"].update(evaluator={"name": "process", "workers": 0})),
                   ["evaluator.workers=0", "≥ 1"]),
}


def _snapshot(d: Path) -> dict[str, bytes]:
    """A run directory's files and contents, but run.lock's, which names its last holder (information only)."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file() and p.name != "run.lock"}


@pytest.mark.parametrize("case", list(RESUME), ids=list(RESUME))
def test_pgrc_resume_refuses_a_bad_run_in_one_line_before_replaying(case, runs, tmp_path, scripts):
    make, words = RESUME[case]
    d = tmp_path / "run"
    shutil.copytree(runs / "syn", d)
    (d / "results.json").unlink()  # unfinished: pgrc-resume would continue it
    make(d)
    before = _snapshot(d)
    line = one_line(run("pgrc-resume", [str(d)], tmp_path, scripts=None if case in AS_INSTALLED else scripts),
                    "pgrc-resume: error: ")
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert _snapshot(d) == before


def test_pgrc_resume_refuses_a_directory_that_holds_only_hydra_files(tmp_path, scripts):
    d = tmp_path / "foreign"
    (d / ".hydra").mkdir(parents=True)
    cfg = run("pgrc", ["--cfg", "job"] + SMALL, tmp_path, scripts=scripts)
    (d / ".hydra" / "config.yaml").write_text(cfg.stdout.replace("  from:", "  from_:"))  # as a run stores it
    line = one_line(run("pgrc-resume", [str(d)], tmp_path), "pgrc-resume: error: ")
    assert "not a pgrc run" in line and "run.json" in line
    assert sorted(p.name for p in d.iterdir()) == [".hydra"]
