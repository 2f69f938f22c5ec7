"""One pass through the engine: a `pgrc` run composes its config once, builds the registry once,
validates and plans once, and hands what it checked to the run (pgrc/commands/run.py)."""

from __future__ import annotations

import collections
import json
import sys

import pytest


def _count_a_run(monkeypatch, argv):
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    import pgrc.api  # noqa: F401  (imported before the wrapping: a module imported during a run would keep a wrapper)
    import pgrc.config
    import pgrc.learning.planning as planning
    import pgrc.plugins
    from pgrc.commands import run as command

    counts = collections.Counter()

    def counted(name, f):
        def g(*a, **k):
            counts[name] += 1
            return f(*a, **k)
        return g

    monkeypatch.setattr(ConfigLoaderImpl, "load_configuration",
                        counted("compose", ConfigLoaderImpl.load_configuration))
    monkeypatch.setattr(pgrc.plugins.Registry, "collect", counted("registry", pgrc.plugins.Registry.collect))
    targets = [("validate", pgrc.config.validate, counted("validate", pgrc.config.validate)),
               ("make_plan", planning.make_plan, counted("plan", planning.make_plan))]
    for name, mod in list(sys.modules.items()):  # every module that imported them by name
        if name.startswith("pgrc") and mod is not None:
            for attr, target, wrapper in targets:
                if getattr(mod, attr, None) is target:
                    monkeypatch.setattr(mod, attr, wrapper)
    monkeypatch.setattr(sys, "argv", ["pgrc", *argv])
    monkeypatch.setenv("PYTHONSAFEPATH", "")  # a multirun sets it for its launcher's children: undone after the test
    command.main()
    return counts


def test_a_run_composes_builds_validates_and_plans_once(tmp_path, monkeypatch):
    run = tmp_path / "run"
    counts = _count_a_run(monkeypatch, ["scenario=synthetic", "seed=1", "rerun=off", "progress=false",
                                        "budget.factor=2", "final.repeats=1", f"hydra.run.dir={run}"])
    assert dict(counts) == {"compose": 1, "registry": 1, "validate": 1, "plan": 1}
    assert json.loads((run / "results.json").read_text())["status"] == "ok"
    assert (run / ".hydra" / "config.yaml").is_file() and (run / "pgrc.log").is_file()


def test_a_bad_input_is_refused_by_that_one_pass_before_anything_is_written(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    with pytest.raises(SystemExit) as info:
        _count_a_run(monkeypatch, ["scenario=synthetic", "repeats=0", f"hydra.run.dir={run}"])
    assert info.value.code == 2 and not run.exists()
    err = capsys.readouterr().err.strip()
    assert err.startswith("pgrc: error: repeats=0 is invalid") and "\n" not in err


def test_a_multiruns_jobs_in_this_process_share_the_commands_registry(tmp_path, monkeypatch):
    sweep = tmp_path / "sweep"
    counts = _count_a_run(monkeypatch, ["-m", "scenario=synthetic", "seed=0,1", "rerun=off", "progress=false",
                                        "budget.factor=2", "final.repeats=1", f"hydra.sweep.dir={sweep}"])
    assert counts["registry"] == 1  # built for the command line, then every job's (Hydra's basic launcher)
    assert counts["plan"] == 4  # each job planned twice: checked before the sweep directory exists, then run
    results = [json.loads(p.read_text()) for p in sorted(sweep.glob("*/results.json"))]
    assert [r["seed"] for r in results] == [0, 1] and all(r["status"] == "ok" for r in results)
