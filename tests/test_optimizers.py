"""PG and PG-RC as the paper's Fig. 1 defines them, on functions whose answer is known."""

import numpy as np
import pytest

from pgrc.errors import ConfigError
from pgrc.optimizers import PG
from pgrc.optimizers.pg_rc import PGRC


def run_iteration(opt, f):
    pts = opt.ask()
    return opt.tell(pts, [f(x) for x in pts])


def test_gradient_has_the_sign_of_a_known_slope():
    rng = np.random.default_rng(0)
    opt = PG(np.full(3, 0.5), np.full(3, 0.1), np.ones(3, bool), rng, policies_factor=40)
    step = run_iteration(opt, lambda x: 1.0 * x[0] - 1.0 * x[1])  # ∂f/∂x0 > 0, ∂f/∂x1 < 0, x2 flat
    assert step.gradient[0] > 0 and step.gradient[1] < 0
    assert opt.x[0] > 0.5 and opt.x[1] < 0.5


def test_zero_group_winning_gives_a_zero_component():
    rng = np.random.default_rng(1)
    opt = PG(np.full(1, 0.5), np.full(1, 0.1), np.ones(1, bool), rng, policies_factor=20)
    x_before = opt.x.copy()
    step = run_iteration(opt, lambda x: -((x[0] - 0.5) ** 2))  # the center is the peak
    assert step.gradient[0] == 0.0
    assert np.array_equal(opt.x, x_before)  # |A| = 0: no step


def test_empty_plus_or_minus_group_gives_a_zero_component():
    opt = PG(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(2))
    opt.ask()
    opt._pending[:] = [[1, 1], [0, -1]]  # parameter 0 never perturbed by −ε
    pts = [np.clip(opt.x + s * opt.eps, 0, 1) for s in opt._pending]  # the points of those signs
    step = opt.tell(pts, [1.0, 0.0])
    assert step.gradient[0] == 0.0 and step.gradient[1] == 1.0


def test_step_length_is_eta_times_eps():
    opt = PG(np.full(4, 0.5), np.full(4, 0.05), np.array([True, False, False, False]),
             np.random.default_rng(3), eta=3.0, policies_factor=10)
    run_iteration(opt, lambda x: x[0])
    assert opt.x[0] - 0.5 == pytest.approx(3.0 * 0.05)
    assert np.array_equal(opt.x[1:], np.full(3, 0.5))  # inactive parameters do not move


def test_points_stay_in_the_unit_box():
    opt = PG(np.full(2, 0.98), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(4), eta=5)
    for _ in range(5):
        pts = opt.ask()
        assert all((p >= 0).all() and (p <= 1).all() for p in pts)
        opt.tell(pts, [x.sum() for x in pts])
    assert (opt.x <= 1).all()


def test_number_of_policies_follows_lambda_k_with_a_floor_of_two():
    opt = PG(np.full(24, 0.5), np.full(24, 0.1), np.ones(24, bool), np.random.default_rng(5))
    assert opt.num_policies() == round(0.7 * 24)
    one = PG(np.full(24, 0.5), np.full(24, 0.1), np.eye(24, dtype=bool)[0], np.random.default_rng(5))
    assert one.num_policies() == 2


def test_relevance_freezes_a_no_effect_parameter_and_keeps_a_strong_one():
    frozen_noeffect, frozen_strong = 0, 0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        noise = np.random.default_rng(100 + seed)
        opt = PGRC(np.full(2, 0.3), np.full(2, 0.05), np.ones(2, bool), rng, eta=1.0,
                   policies_factor=15, relevance_threshold=0.03, relevance_rule="paper")
        for _ in range(30):
            if opt.active[1]:
                run_iteration(opt, lambda x: x[0] + noise.normal(0, 1e-3))  # x1 has no effect
        frozen_noeffect += not opt.active[1]
        frozen_strong += not opt.active[0]
    assert frozen_noeffect >= 9  # the no-effect parameter leaves J (the 0-group often wins for it)
    assert frozen_strong == 0  # the strong one always stays


def test_relevance_is_the_forgetting_weighted_mean_of_the_unit_gradient():
    opt = PGRC(np.full(1, 0.2), np.full(1, 0.1), np.ones(1, bool), np.random.default_rng(6),
               policies_factor=10, relevance_threshold=0.0, forgetting=0.5, relevance_rule="paper")
    steps = [run_iteration(opt, f) for f in (lambda x: x[0], lambda x: -x[0], lambda x: x[0])]
    g = [s.direction[0] for s in steps]
    expected = abs((0.25 * g[0] + 0.5 * g[1] + g[2]) / (0.25 + 0.5 + 1))
    assert steps[-1].relevance[0] == pytest.approx(expected)


def test_relevance_warmup_delays_freezing():
    opt = PGRC(np.full(1, 0.5), np.full(1, 0.1), np.ones(1, bool), np.random.default_rng(7),
               policies_factor=20, relevance_threshold=0.5, relevance_warmup=2, relevance_rule="paper")
    flat = lambda x: 1.0
    run_iteration(opt, flat)
    run_iteration(opt, flat)
    assert opt.active[0]  # still within the warm-up
    run_iteration(opt, flat)
    assert not opt.active[0] and opt.converged and opt.num_policies() == 0


@pytest.mark.parametrize("kwargs, key", [
    ({"relevance_threshold": 1.5}, "algorithm.relevance_threshold"),
    ({"forgetting": 1.0}, "algorithm.forgetting"),
    ({"relevance_warmup": -1}, "algorithm.relevance_warmup"),
    ({"eta": 0.0}, "algorithm.eta"),
    ({"average": 0}, "algorithm.average"),
    ({"relevance_confidence": 0.0}, "algorithm.relevance_confidence"),
])
def test_bad_constants_fail_at_construction_naming_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        PGRC(np.full(1, 0.5), np.full(1, 0.1), np.ones(1, bool), np.random.default_rng(0), **kwargs)


def test_the_recommendation_is_the_mean_of_the_last_centers_and_restarts_at_a_jump():
    """PG returns the mean of its last ``average`` centers (iterate averaging); a jump (contiguity)
    starts a new trail; ``average=1`` returns the center itself, as the paper does."""
    slope = lambda x: float(x[0] - x[1])  # noqa: E731
    opt = PG(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(3), average=3)
    centers = [opt.center.copy()]
    assert np.array_equal(opt.recommendation(), centers[0])
    for _ in range(5):
        run_iteration(opt, slope)
        centers.append(opt.center.copy())
        assert np.allclose(opt.recommendation(), np.mean(centers[-3:], axis=0))
    assert not np.allclose(opt.recommendation(), opt.center)  # it climbed: the mean lags
    opt.tell([opt.center], [slope(opt.center)], kind="center")
    assert opt.tell([np.array([0.2, 0.9])], [10.0], kind="foreign").adopted == 0  # contiguity: a jump
    assert np.array_equal(opt.recommendation(), [0.2, 0.9])
    run_iteration(opt, slope)
    assert np.allclose(opt.recommendation(), (np.array([0.2, 0.9]) + opt.center) / 2)
    last = PG(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(3), average=1)
    for _ in range(3):
        run_iteration(last, slope)
        assert np.array_equal(last.recommendation(), last.center)
