"""Scenario options are dataclasses (``Scenario.Options``): defaults in one place, absurd values and
unknown keys refused in one line, from Python and from the command line."""

from __future__ import annotations

import math
import pickle
import subprocess

import pytest

from conftest import command
from pgrc.errors import ConfigError
from pgrc_plugins.synthetic.scenario import Synthetic


@pytest.mark.parametrize("noise", [-1, -1e-9, math.nan, math.inf, 1.5, "0.1", None])
def test_synthetic_noise_outside_0_1_is_refused_in_one_line(noise):
    with pytest.raises(ConfigError, match=rf"^scenario.options.noise={noise!r} is invalid; valid: a number in \[0, 1\]"):
        Synthetic(noise=noise)


def test_synthetic_options_have_their_default_and_pickle():
    assert Synthetic().options.noise == 0.03 and Synthetic(noise=0).noise == 0.0
    clone = pickle.loads(pickle.dumps(Synthetic(noise=0.2)))
    assert clone.options == Synthetic(noise=0.2).options
    with pytest.raises(ConfigError, match="^unknown key .scenario.options.nosie.; valid keys of scenario.options: noise$"):
        Synthetic(nosie=0.1)


@pytest.mark.slow  # a console script
@pytest.mark.parametrize("overrides, line", [
    (["scenario=synthetic", "scenario.options.noise=-1"], "pgrc: error: scenario.options.noise=-1.0 is invalid; valid: a number in [0, 1]"),
    (["scenario=synthetic", "scenario.options.noise=nan"], "pgrc: error: scenario.options.noise=nan is invalid; valid: a number in [0, 1]"),
    (["scenario.options.settle=1e9"], "pgrc: error: scenario.options.settle=1000000000.0 is invalid; valid: a number in [0, 5]"),
    (["scenario.options.friction_noise=5"], "pgrc: error: scenario.options.friction_noise=5.0 is invalid; valid: a number in [0, 1)"),
    (["+scenario.options.bogus=1"], "pgrc: error: unknown key 'scenario.options.bogus'; valid keys of scenario.options: ball_distance, "),
])
def test_a_bad_scenario_option_on_the_command_line_fails_before_any_experiment(tmp_path, overrides, line):
    run_dir = tmp_path / "run"
    proc = subprocess.run(command("pgrc") + overrides + ["rerun=off", f"hydra.run.dir={run_dir}"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(line) and proc.stderr.count("\n") == 1, proc.stderr
    assert not (run_dir / "evaluations.jsonl").exists()
