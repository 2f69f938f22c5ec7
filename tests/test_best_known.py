"""The best points known (plugins/soccer/best_known.json, experiments/search_best.py): the named
starts best_S1 .. best_S5 and best resolve through a learner, lie inside every window, and the
data file says how they were found (slow tier: the soccer world's start resolution)."""

import json

import pytest

from pgrc.config import RunConfig, ScenarioConfig
from pgrc.learning.learner import Learner
from pgrc.learning.start import StartConfig
from pgrc_plugins.soccer.groups_attack import BEST_KNOWN, best_known_starts

from conftest import PAPER, UNUSED

pytestmark = pytest.mark.slow


def learner(start: str, registry, tmp_path) -> Learner:
    cfg = RunConfig(strategies=PAPER, scenario=ScenarioConfig(name="attack_left"), progress=False,
                    extra_parameters=UNUSED, start=StartConfig(from_=start))
    return Learner(cfg, registry, tmp_path)  # building a learner runs no experiment


def test_the_data_file_records_every_strategy_its_seeds_and_its_command():
    data = json.loads(BEST_KNOWN.read_text(encoding="utf-8"))
    assert set(data["strategies"]) == set(PAPER) and data["best"] in PAPER
    assert len(data["fresh_seeds"]) >= 100 and min(data["fresh_seeds"]) >= 90_000
    assert data["command"].startswith("experiments/search_best.py") and data["date"] and data["budget"]
    for s, row in data["strategies"].items():
        assert len(row["params"]) == 38, s  # gait 11, control 4, kick 23: the paper's 24th is no world's
        assert row["ci95"] > 0 and row["F"] >= row["first_try_F"], s  # the first try is one candidate
    best = max(data["strategies"], key=lambda s: data["strategies"][s]["F"])
    assert data["best"] == best


def test_best_S4_resolves_to_its_point_inside_every_window(registry, tmp_path):
    start = learner("best_S4", registry, tmp_path)
    values = start.space.as_dict(start.x0)
    point = best_known_starts()["best_S4"]
    assert {n: values[n] for n in point} == pytest.approx(point, abs=1e-9)
    assert start.start["source"] == {"kind": "named", "name": "best_S4", "ignored": []}
    sp = start.space
    for name, v in point.items():
        i = sp.index(name)
        assert sp.low[i] - 1e-12 <= v <= sp.high[i] + 1e-12, name
    assert values["kick.unused"] == 0.5  # what no chain reads keeps the first try's value
    first = learner("default", registry, tmp_path)
    assert values != first.space.as_dict(first.x0)  # not the first try


def test_best_is_the_best_strategys_point(registry, tmp_path):
    data = json.loads(BEST_KNOWN.read_text(encoding="utf-8"))
    starts = best_known_starts()
    assert set(starts) == {f"best_{s}" for s in PAPER} | {"best"}
    assert starts["best"] == starts[f"best_{data['best']}"]
    values = learner("best", registry, tmp_path)
    assert values.space.as_dict(values.x0)["gait.period"] == pytest.approx(starts["best"]["gait.period"])
