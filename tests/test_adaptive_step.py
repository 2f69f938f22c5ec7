"""The adaptive step (algorithm.step_rule=adaptive, pgrc's PG-RC default; PG and the paper keep η·ε)."""

import numpy as np
import pytest

from pgrc.errors import ConfigError
from pgrc.optimizers import PG
from pgrc.optimizers.pg_rc import PGRC


def climb(opt, f, iterations):
    """The learner's loop on a noise-free f: the step multipliers and the centers."""
    scales, centers = [], []
    for _ in range(iterations):
        pts = opt.ask()
        opt.tell(pts, [f(x) for x in pts])
        scales.append(opt.step_scale)
        centers.append(opt.x.copy())
    return scales, centers


def test_the_adaptive_step_grows_while_steps_agree_and_halves_when_one_turns_back():
    f = lambda x: -float((x[0] - 0.95) ** 2)  # noqa: E731: one parameter, its optimum 0.45 away
    opt = PG(np.array([0.5]), np.array([0.1]), np.ones(1, bool), np.random.default_rng(0), step_rule="adaptive",
             policies_factor=10)
    scales, centers = climb(opt, f, 12)
    first_back = next(i for i in range(1, 12) if centers[i][0] < centers[i - 1][0])  # it overshot and turned
    assert scales[first_back - 1] > 1.0  # it grew on the way up...
    assert scales[first_back] == pytest.approx(scales[first_back - 1] / 2)  # ...and halved at the turn
    assert min(scales) >= 0.5 and max(scales) <= 2.0  # within [step_min, step_max]
    assert abs(centers[-1][0] - 0.95) < 0.1 * 3 * 0.5 + 1e-9  # it ends within its smallest step


def test_the_fixed_step_is_pgs_and_the_papers():
    f = lambda x: -float((x[0] - 0.95) ** 2)  # noqa: E731
    pg = PG(np.array([0.5]), np.array([0.1]), np.ones(1, bool), np.random.default_rng(0), policies_factor=10)
    scales, centers = climb(pg, f, 6)
    assert set(scales) == {1.0} and all(abs(abs(b[0] - a[0]) - 0.3) < 1e-9 or b[0] in (0.0, 1.0)
                                        for a, b in zip(centers, centers[1:]) if a[0] != b[0])
    assert PG.Options().step_rule == "fixed" and PGRC.Options().step_rule == "adaptive"


@pytest.mark.parametrize("kwargs, key", [
    ({"step_rule": "rprop"}, "algorithm.step_rule"),
    ({"step_min": 0.0}, "algorithm.step_min"),
    ({"step_min": 1.5}, "algorithm.step_min"),
    ({"step_min": 0.8, "step_max": 0.5}, "algorithm.step_max"),
    ({"step_max": 11.0}, "algorithm.step_max"),
])
def test_bad_step_options_fail_naming_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        PG(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(0), **kwargs)


def compose(overrides):
    from hydra import compose as hydra_compose, initialize_config_module

    import pgrc.commands.run

    pgrc.commands.run.register_configs()
    with initialize_config_module(pgrc.commands.run.CONFIG_MODULE, version_base="1.3"):
        return hydra_compose("config", overrides=overrides).algorithm


@pytest.mark.parametrize("overrides, name, step", [
    ([], "pgrc", "adaptive"),  # pgrc's PG-RC
    (["algorithm=pg"], "pg", "fixed"),
    (["algorithm=pgrc_paper"], "pgrc_paper", "fixed"),  # the paper's PG-RC
    (["experiment=paper"], "pgrc", "fixed"),  # the paper's protocol keeps η·ε, η = 3
    (["experiment=paper", "algorithm=pg"], "pg", "fixed"),
    (["experiment=paper", "algorithm.step_rule=adaptive"], "pgrc", "adaptive"),  # the command line wins
    (["experiment=paper", "algorithm=cmaes"], "cmaes", None),  # no step to set
])
def test_the_paper_protocol_keeps_the_fixed_step_and_pgrc_adapts_it(overrides, name, step):
    alg = compose(overrides)
    assert alg.name == name and alg.get("step_rule") == step and alg.get("eta", 3.0) == 3.0
