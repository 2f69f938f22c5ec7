"""Options declared with their meaning and bounds (``pgrc.options.option``), checked in one place
(``check_fields``) and printed by ``pgrc-plugins --options``."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Optional

import pytest

from pgrc.errors import ConfigError
from pgrc.options import check_fields, describe, option


@dataclasses.dataclass
class Demo:
    closed: float = option(0.5, "a share", low=0, high=1)
    half_open: float = option(3.0, "η", low=0, high=100, low_open=True)
    open_: float = option(0.8, "λ", low=0, high=1, low_open=True, high_open=True)
    floor: float = option(1e-11, "a tolerance", low=0)
    count: int = option(3, "centers averaged", low=1, high=100, integer=True)
    many: int = option(2, "re-runs", low=0, integer=True)
    nullable: Optional[int] = option(None, "race evaluations", low=2, high=100000, integer=True, none="max_share decides")
    limit: Optional[float] = option(None, "wall s", low=0, low_open=True, inf="no limit", none="derived")
    rule: str = option("evidence", "the rule", choices=("paper", "evidence"))
    flag: bool = option(True, "a switch")
    address: str = option("local", "where", valid="give local, auto or host:port")
    plain: float = 1.0  # no metadata: not checked here

    def __post_init__(self) -> None:
        check_fields(self, "algorithm")


def refused(**values) -> str:
    with pytest.raises(ConfigError) as err:
        Demo(**values)
    line = str(err.value)
    assert "\n" not in line
    return line


def test_the_defaults_are_accepted_and_the_bounds_themselves_where_closed():
    Demo()
    Demo(closed=0, half_open=100, floor=0, count=1, many=0, nullable=2, limit=math.inf, rule="paper", flag=False)
    Demo(closed=1, count=100, nullable=100000, limit=1e-9, plain=-5.0)  # a plain field is not checked


@pytest.mark.parametrize("key, value, words", [
    ("closed", -0.1, "must be in [0, 1]"),
    ("closed", 1.5, "must be in [0, 1]"),
    ("half_open", 0, "must be in (0, 100]"),
    ("half_open", 0.0, "algorithm.half_open=0.0 is invalid; must be in (0, 100] (η; default 3)"),
    ("open_", 0.0, "must be in (0, 1)"),
    ("open_", 1.0, "must be in (0, 1)"),
    ("floor", -1e-12, "must be ≥ 0"),
    ("count", 0, "must be an integer in [1, 100]"),
    ("count", 101, "must be an integer in [1, 100]"),
    ("count", 3.0, "algorithm.count=3.0 is invalid; must be an integer in [1, 100]"),
    ("count", True, "algorithm.count=True"),
    ("many", -1, "must be an integer ≥ 0"),
    ("nullable", 1, "must be an integer in [2, 100000] or null (max_share decides)"),
    ("nullable", 1.5, "algorithm.nullable=1.5"),
    ("limit", 0, "must be > 0, inf (no limit) or null (derived)"),
    ("rule", "bogus", "algorithm.rule='bogus' is invalid; valid: paper, evidence (the rule; default evidence)"),
    ("rule", None, "valid: paper, evidence"),
    ("flag", 1, "algorithm.flag=1 is invalid; must be true or false (a switch; default true)"),
    ("flag", 0, "must be true or false"),
    ("flag", "yes", "must be true or false"),
    ("address", "", "algorithm.address='' is invalid; give local, auto or host:port (where; default local)"),
    ("address", 3, "give local, auto or host:port"),
])
def test_a_value_outside_its_metadata_is_refused_in_one_line(key, value, words):
    assert words in refused(**{key: value})


@pytest.mark.parametrize("key", ["closed", "half_open", "open_", "floor", "count", "nullable", "limit"])
@pytest.mark.parametrize("value", [math.nan, -math.inf, "0.5", [1]])
def test_nan_minus_inf_strings_and_lists_are_no_numbers(key, value):
    assert refused(**{key: value}).startswith(f"algorithm.{key}={value!r} is invalid; must be ")


@pytest.mark.parametrize("key", ["closed", "half_open", "floor", "count", "many"])
def test_plus_inf_only_where_declared(key):
    assert f"algorithm.{key}=inf is invalid" in refused(**{key: math.inf})
    assert Demo(limit=math.inf).limit == math.inf


def test_none_is_refused_where_null_means_nothing():
    for key in ("closed", "count", "flag", "address"):
        assert f"algorithm.{key}=None is invalid" in refused(**{key: None})


def test_the_world_wording():
    @dataclasses.dataclass
    class World:
        noise: float = option(0.03, "σ of the noise", low=0.0, high=1.0)
        friction: float = option(0.1, "a", low=0.0, high=1.0, high_open=True)

        def __post_init__(self) -> None:
            check_fields(self, "scenario.options", wording="valid")

    with pytest.raises(ConfigError, match=r"^scenario.options.noise=-1 is invalid; valid: a number in \[0, 1\] "
                                          r"\(σ of the noise; default 0.03\)$"):
        World(noise=-1)
    with pytest.raises(ConfigError, match=r"^scenario.options.friction=1.0 is invalid; valid: a number in \[0, 1\)"):
        World(friction=1.0)


def test_a_subclass_that_changes_a_default_keeps_the_meaning_and_bounds():
    @dataclasses.dataclass
    class Wider(Demo):
        closed: float = 0.9

    assert Wider().closed == 0.9
    with pytest.raises(ConfigError, match=r"algorithm.closed=2 is invalid; must be in \[0, 1\] \(a share; default 0.9\)"):
        Wider(closed=2)
    assert [d for d in describe(Wider) if d["key"] == "closed"] == [
        {"key": "closed", "default": 0.9, "meaning": "a share", "valid": "[0, 1]"}]


def test_a_default_outside_its_own_bounds_is_a_mistake_of_the_declaration():
    with pytest.raises(ValueError, match="outside its own range"):
        option(2.0, "a share", low=0, high=1)


def test_describe_gives_default_valid_and_meaning_and_nothing_for_a_plain_field():
    rows = {d["key"]: d for d in describe(Demo)}
    assert rows["half_open"] == {"key": "half_open", "default": 3.0, "meaning": "η", "valid": "(0, 100]"}
    assert rows["nullable"]["valid"] == "an integer in [2, 100000]; null: max_share decides"
    assert rows["limit"]["valid"] == "> 0; inf: no limit; null: derived"
    assert rows["rule"]["valid"] == "one of: paper, evidence" and rows["flag"]["valid"] == "true or false"
    assert rows["plain"] == {"key": "plain", "default": 1.0, "meaning": "", "valid": ""}


def test_the_converted_options_keep_their_messages():
    from pgrc.config import RunConfig, SelectionConfig, validate
    from pgrc.optimizers import PG
    from pgrc.optimizers.pg_rc import PGRC

    with pytest.raises(ConfigError, match=r"^algorithm.step_min=0.0 is invalid; must be in \[0.01, 1\]"):
        PG.Options(step_min=0.0)
    with pytest.raises(ConfigError, match=r"^algorithm.step_max=0.1 is invalid; must be in \[step_min=0.5, 10\]"):
        PG.Options(step_max=0.1)
    with pytest.raises(ConfigError, match=r"^algorithm.evidence_keep=0.4 is invalid; must be > evidence_threshold"):
        PGRC.Options(evidence_keep=0.4)
    with pytest.raises(ConfigError, match=r"^algorithm.relevance_probe=1 is invalid; must be true or false"):
        PGRC.Options(relevance_probe=1)
    with pytest.raises(ConfigError, match=r"valid: fixed, adaptive"):
        PGRC.Options(step_rule="bogus")
    with pytest.raises(ConfigError, match=r"^selection.budget=0 is invalid; must be null .* or an integer ≥ 2"):
        validate(RunConfig(selection=SelectionConfig(budget=0)))


def test_pgrc_plugins_prints_the_meaning_and_range_of_algorithm_eta(capsys, monkeypatch):
    from pgrc.commands.plugins import main

    monkeypatch.setenv("COLUMNS", "200")
    main(["--options", "pgrc"])
    out = capsys.readouterr().out
    eta = next(line for line in out.splitlines() if "algorithm.eta " in line)
    assert "[0.01, 100]" in eta and "step size in units of ε" in eta and " 3 " in eta
    assert "algorithm.relevance_rule" in out and "one of: paper, evidence" in out
    assert "algorithm.sigma0" not in out  # only the plugin named pgrc

    main(["--json"])
    data = json.loads(capsys.readouterr().out)
    pgrc = next(o for o in data["optimizers"] if o["name"] == "pgrc")
    eta = next(d for d in pgrc["option_details"] if d["key"] == "eta")
    assert eta["default"] == 3.0 and eta["valid"] == "[0.01, 100]" and "units of ε" in eta["meaning"]
    assert pgrc["options"]["eta"] == 3.0  # the defaults as before
    assert {s["name"] for s in data["engine"]} == {"budget", "final", "selection", "faults"}


def test_pgrc_plugins_options_of_an_unknown_name_fail_in_one_line(capsys):
    from pgrc.commands.plugins import main

    with pytest.raises(SystemExit) as exit_:
        main(["--options", "nosuch"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.count("\n") == 1 and "nosuch" in err and "pgrc" in err
