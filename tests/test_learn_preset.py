"""experiment=learn, pgrc's own protocol for the soccer world, beside experiment=paper (the paper's)."""

from __future__ import annotations

import pytest
from hydra import compose as hydra_compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

import pgrc.commands.run


def compose(overrides):
    pgrc.commands.run.register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
            return OmegaConf.to_object(hydra_compose("config", overrides=overrides))
    finally:
        GlobalHydra.instance().clear()


@pytest.mark.parametrize("algorithm", ["pg", "pgrc", "cmaes"])
def test_the_learn_preset_is_the_papers_budget_with_common_random_numbers(algorithm):
    learn, paper = compose(["experiment=learn", f"algorithm={algorithm}"]), compose(["experiment=paper", f"algorithm={algorithm}"])
    assert list(learn.strategies) == ["S1", "S2", "S3", "S4", "S5"] == list(paper.strategies)
    assert learn.budget.factor == paper.budget.factor == 10  # the paper's 10·k evaluations per layer
    assert learn.common_random_numbers is True and paper.common_random_numbers is False
    assert (learn.repeats, learn.algorithm.eps, learn.final.repeats) == (2, 0.1, 10)  # docs/reports/learn-protocol.md
    # every layer learns on whole chains in pgrc's protocol; the paper's layers each on their own terms
    assert learn.fitness.whole_chain is True and paper.fitness.whole_chain is False
    assert compose([]).fitness.whole_chain is True  # the demo
    assert [p["name"] for p in learn.extra_parameters["kick"]] == ["unused"]  # the paper's 24th kick parameter


def test_the_demo_is_the_learn_protocol_run_with_pgrc():
    """`pgrc` is `pgrc experiment=learn algorithm=pgrc` on two worker processes: what
    docs/reports/first_try.md measures of that arm is what the demo does."""
    import dataclasses

    demo, learn = (dataclasses.asdict(compose(o)) for o in ([], ["experiment=learn", "algorithm=pgrc"]))
    assert demo["evaluator"]["name"] == "process" and demo["evaluator"]["workers"] == 2
    for key in set(demo) | set(learn):
        if key != "evaluator":
            assert demo.get(key) == learn.get(key), key


def test_a_bad_value_on_top_of_the_learn_preset_is_refused_in_one_line():
    from pgrc.config import validate
    from pgrc.errors import ConfigError

    cfg = compose(["experiment=learn", "repeats=0"])
    with pytest.raises(ConfigError, match=r"^repeats=0 is invalid") as err:
        validate(cfg)
    assert "\n" not in str(err.value)
