"""Where learning starts (pgrc/learning/start.py): default, named, an earlier run, overrides; best_params.yaml."""

import math
import subprocess

import numpy as np
import pytest
from omegaconf import OmegaConf

from pgrc.api import run
from pgrc.config import BudgetConfig, FinalConfig, RunConfig, ScenarioConfig
from pgrc.errors import ConfigError
from pgrc.learning.learner import Learner
from pgrc.learning.start import StartConfig, start_overrides
from pgrc_plugins.soccer.gait import GAIT_GROUP
from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP, SERVO_RANGE_DEG, reference_kick

from conftest import PAPER, UNUSED, command

SYN = dict(strategies=PAPER, extra_parameters=UNUSED, progress=False, budget=BudgetConfig(factor=2.0),
           final=FinalConfig(repeats=1), repeats=1)


def synthetic(**kw):
    return RunConfig(**{**SYN, **kw})


@pytest.fixture(scope="module")
def earlier_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("earlier")
    return d, run(synthetic(seed=3), d)


def test_a_run_records_its_start_and_writes_best_params_in_raw_units(earlier_run):
    d, res = earlier_run
    assert res["start"]["from"] == "default" and res["start"]["source"]["kind"] == "default"
    best = OmegaConf.to_container(OmegaConf.load(d / "best_params.yaml"))
    assert best["best"] == res["best"]["strategy"]
    for name, entry in res["strategies"].items():
        flat = {f"{g}.{p}": v for g, ps in best["strategies"][name]["params"].items() for p, v in ps.items()}
        assert flat == pytest.approx(entry["params"], rel=0, abs=1e-12)  # raw values, not normalized
        assert best["strategies"][name]["behaviors"] == entry["behaviors"]


def test_start_from_a_run_dir_takes_its_best_strategy_or_a_named_one(earlier_run, tmp_path, registry):
    d, res = earlier_run
    for source, strategy in ((str(d), res["best"]["strategy"]), (f"{d}:S4", "S4"), (f"{d / 'best_params.yaml'}:S2", "S2")):
        learner = Learner(synthetic(start=StartConfig(from_=source)), registry, tmp_path)
        want = res["strategies"][strategy]["params"]
        got = learner.space.as_dict(learner.x0)
        assert got == pytest.approx(want, abs=1e-9), source
        assert learner.start["source"]["strategy"] == strategy


def test_a_run_started_from_another_starts_its_first_layer_there(earlier_run, tmp_path):
    d, res = earlier_run
    again = run(synthetic(seed=4, start=StartConfig(from_=f"{d}:S1"), layers=[]), tmp_path / "again")
    want = res["strategies"]["S1"]["params"]
    assert again["start"]["values"] == pytest.approx(want, abs=1e-9)
    # nothing learned (layers=[]): the start point is every session's only center
    assert again["strategies"]["S1"]["params"] == pytest.approx(want, abs=1e-9)


def test_set_overrides_one_parameter_and_is_checked_against_its_bounds(registry, tmp_path):
    space = Learner(synthetic(), registry, tmp_path).space
    i = space.index("kick.k1_tilt1")
    mid = float((space.low[i] + space.high[i]) / 2)
    learner = Learner(synthetic(start=StartConfig(set={"kick": {"k1_tilt1": mid}})), registry, tmp_path)
    assert learner.space.to_raw(learner.x0)[i] == pytest.approx(mid)
    assert learner.start["set"] == {"kick.k1_tilt1": mid}
    flat = Learner(synthetic(start=StartConfig(set={"kick.k1_tilt1": mid})), registry, tmp_path)
    assert np.allclose(flat.x0, learner.x0)
    bad = [
        ({"kick": {"k1_tilt1": float(space.high[i]) + 1.0}}, "start.set.kick.k1_tilt1"),
        ({"kick": {"nope": 0.1}}, "start.set.kick.nope"),
        ({"kick": {"k1_tilt1": "high"}}, "start.set.kick.k1_tilt1"),
    ]
    for values, key in bad:
        with pytest.raises(ConfigError) as e:
            Learner(synthetic(start=StartConfig(set=values)), registry, tmp_path)
        msg = str(e.value)
        assert msg.startswith(key) and "\n" not in msg, msg


def test_an_unknown_start_is_refused_naming_the_valid_ones(registry, tmp_path):
    with pytest.raises(ConfigError, match=r"start.from=nowhere: unknown start; valid: default, RUN_DIR"):
        Learner(synthetic(start=StartConfig(from_="nowhere")), registry, tmp_path)
    with pytest.raises(ConfigError, match=r"neither results.json nor best_params.yaml"):
        Learner(synthetic(start=StartConfig(from_=str(tmp_path))), registry, tmp_path)


def test_the_soccer_reference_start_is_the_searched_kick_and_lies_in_the_windows(registry, tmp_path):
    cfg = RunConfig(strategies=PAPER, scenario=ScenarioConfig(name="attack_left"), progress=False,
                    start=StartConfig(from_="reference"))
    learner = Learner(cfg, registry, tmp_path)  # building a learner runs no experiment
    values = learner.space.as_dict(learner.x0)
    ref = reference_kick()
    assert {k: values[f"kick.{k}"] for k in ref} == pytest.approx(ref, abs=1e-9)
    default = Learner(RunConfig(strategies=PAPER, scenario=ScenarioConfig(name="attack_left"), progress=False),
                      registry, tmp_path)
    assert default.space.as_dict(default.x0)["kick.k1_tilt2"] != pytest.approx(ref["k1_tilt2"])  # ⁰X is not the reference
    assert learner.start["source"] == {"kind": "named", "name": "reference", "ignored": []}


def test_windows_give_a_few_degrees_of_perturbation_and_stay_inside_the_servo_ranges():
    for p in KICK_GROUP.parameters:
        suffix = p.name[3:]
        if suffix in SERVO_RANGE_DEG:
            lo, hi = SERVO_RANGE_DEG[suffix]
            assert math.radians(lo) - 1e-12 <= p.low <= p.init <= p.high <= math.radians(hi) + 1e-12  # a servo limit may end a window
            assert math.degrees(0.1 * p.delta) <= 5.0 + 1e-9, p.name  # ε ≤ 5° on every keyframe joint
        else:
            assert 0.1 * p.delta <= 0.03 + 1e-9  # holds: ε ≤ 30 ms
    eps = {p.name: 0.1 * p.delta for p in (*GAIT_GROUP.parameters, *CONTROL_GROUP.parameters)}
    # s, m: the period's window reaches down to 0.25 s, past the fastest trot (0.35 s), so ε is 40 ms
    assert eps["period"] <= 0.04 + 1e-12 and eps["max_stride"] <= 0.006 + 1e-12
    assert math.degrees(eps["chin_tilt"]) <= 2.0 + 1e-9


def test_the_command_line_spells_start_as_the_issue_does(tmp_path):
    assert start_overrides(["start.from=reference", "start.set.kick.k1_tilt1=-1.1", "seed=2"]) == [
        "start.from_=reference", "+start.set.kick.k1_tilt1=-1.1", "seed=2"]
    proc = subprocess.run(command("pgrc") + ["scenario=synthetic", "start.from=nowhere", "rerun=off", "progress=False",
                                             f"hydra.run.dir={tmp_path / 'r'}"], capture_output=True, text=True, cwd=tmp_path)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "start.from=nowhere" in lines[0], proc.stderr
