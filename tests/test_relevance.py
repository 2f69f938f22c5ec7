"""pgrc's relevance rule (pgrc.optimizers.relevance) and its use by PG-RC, on functions whose answer is known."""

import math

import numpy as np
import pytest

from pgrc.optimizers import relevance as R
from pgrc.errors import ConfigError
from pgrc.optimizers.pg_rc import PGRC


def window(rng, fn, iterations=3, p=17, n=24, noise=0.01):
    signs = [rng.integers(-1, 2, size=(p, n)) for _ in range(iterations)]
    fits = [np.array([fn(s) for s in S]) + rng.normal(0, noise, p) for S in signs]
    return signs, fits


def test_chi2_quantile_is_the_closed_form():
    assert R.chi2_2_quantile(1 - math.exp(-1)) == pytest.approx(2.0)
    assert R.chi2_2_quantile(0.5) == pytest.approx(2 * math.log(2))


def test_robust_centring_clips_a_wild_experiment_and_centres():
    f = np.array([0.50, 0.52, 0.49, 0.51, 0.50, 50.0])
    c = R.robust_centred(f)
    assert c.mean() == pytest.approx(0.0, abs=1e-12)
    assert c.max() < 0.2  # the 50 became a few robust standard deviations, not 50
    assert np.array_equal(R.robust_centred(np.ones(4)), np.zeros(4))  # all equal: nothing to say


def test_evidence_has_the_no_effect_level_when_nothing_matters():
    """With a fitness that ignores every parameter, E_j is about χ²₂: P(E/2 ≤ L) ≈ 1 − e^(−L)."""
    rng = np.random.default_rng(0)
    levels = []
    for _ in range(60):
        ev = R.pooled_evidence(*window(rng, lambda s: 0.0))
        levels.append(ev.level)
    lv = np.concatenate(levels)
    assert 0.5 < np.median(lv) < 0.9  # ln 2 ≈ 0.69
    assert 0.58 < np.mean(lv <= 1.0) < 0.78  # 1 − e^(−1) ≈ 0.63; slightly conservative (more often low)


def test_joint_regression_removes_the_other_parameters_interference():
    """Twenty strong parameters and four with no effect, almost no noise: the pooled slopes are
    the true ones (in score units), which per-parameter mean differences cannot give at p = 17."""
    a = np.r_[np.linspace(0.5, 1.5, 20), np.zeros(4)]
    rng = np.random.default_rng(1)
    ev = R.pooled_evidence(*window(rng, lambda s: float(a @ s), iterations=3, noise=1e-3))
    assert np.allclose(ev.slope[:20], a[:20], rtol=0.05)
    assert np.all(np.abs(ev.t_lin[:20]) > 50)
    assert np.all(np.abs(ev.slope[20:]) < 0.05)


def test_curvature_reveals_a_parameter_at_its_optimum():
    rng = np.random.default_rng(2)
    ev = R.pooled_evidence(*window(rng, lambda s: -1.0 * s[0] ** 2 + 0.5 * s[1], iterations=6, noise=0.05))
    assert abs(ev.t_lin[0]) < 3 and ev.t_curv[0] < -5  # no slope, a clear optimum
    assert ev.t_lin[1] > 5


def test_too_few_policies_give_no_answer():
    rng = np.random.default_rng(3)
    signs, fits = window(rng, lambda s: s[0], iterations=1)  # 17 rows, 24 slopes
    assert R.pooled_evidence(signs, fits) is None


def test_unperturbed_parameters_get_no_evidence():
    rng = np.random.default_rng(4)
    signs, fits = window(rng, lambda s: s[0])
    for S in signs:
        S[:, 5] = 0
    ev = R.pooled_evidence(signs, fits)
    assert np.isnan(ev.level[5]) and np.isfinite(ev.level[0])


def evidence(slope, se, t_curv=None):
    slope, se = np.asarray(slope, float), np.asarray(se, float)
    t_curv = np.zeros_like(slope) if t_curv is None else np.asarray(t_curv, float)
    return R.Evidence(slope / se, t_curv, 10, slope, se)


def test_relative_decision_freezes_what_surely_matters_little():
    ev = evidence([10.0, 0.1, 5.0, 2.0], [1.0, 1.0, 1.0, 1.0])
    active = np.ones(4, bool)
    new, frozen, readmitted = R.decide_relative(ev, active, active, kappa=0.3)
    # reference r = 10 − 1 = 9; κ·r = 2.7: 0.1 + 1 < 2.7 freezes; 2 + 1 = 3 ≥ 2.7 stays (not sure enough)
    assert frozen == [1] and readmitted == [] and list(new) == [True, False, True, True]


def test_relative_decision_keeps_a_parameter_at_its_optimum():
    ev = evidence([10.0, 0.1], [1.0, 1.0], t_curv=[0.0, -4.0])
    new, frozen, _ = R.decide_relative(ev, np.ones(2, bool), np.ones(2, bool), kappa=0.3)
    assert frozen == [] and new.all()


def test_relative_decision_waits_until_some_effect_is_vouched_for():
    ev = evidence([0.5, 0.1, 0.3], [1.0, 1.0, 1.0])  # every lower bound ≤ 0
    new, frozen, _ = R.decide_relative(ev, np.ones(3, bool), np.ones(3, bool), kappa=0.3)
    assert frozen == [] and new.all()


def test_relative_decision_readmits_a_frozen_parameter_that_now_matters():
    ev = evidence([10.0, 6.0, 0.0], [1.0, 1.0, 1.0])
    active = np.array([True, False, True])
    new, frozen, readmitted = R.decide_relative(ev, active, np.ones(3, bool), kappa=0.3)
    assert readmitted == [1] and frozen == [2] and list(new) == [True, True, False]


def test_chi2_decision_freezes_keeps_and_readmits():
    th = R.Thresholds(freeze=1.0, keep=9.0, readmit=12.0)
    E = np.array([0.5, 20.0, 3.0, 15.0, np.nan])
    active = np.array([True, True, True, False, True])
    kept = np.zeros(5, bool)
    new, kept, frozen, readmitted = R.decide(E, active, np.ones(5, bool), kept, th)
    assert frozen == [0] and readmitted == [3]
    assert list(new) == [False, True, True, True, True] and list(kept) == [False, True, False, True, False]


def run(opt, f, iterations):
    for _ in range(iterations):
        if opt.converged:
            break
        pts = opt.ask()
        opt.tell(pts, [f(x) for x in pts])


def test_pgrc_freezes_no_effect_parameters_and_keeps_strong_ones():
    """Eight strong parameters far from their optimum, eight with no effect; low noise."""
    n = 16
    frozen_none = frozen_strong = 0
    for seed in range(5):
        noise = np.random.default_rng(100 + seed)
        f = lambda x: -float(np.sum((x[:8] - 0.9) ** 2)) + noise.normal(0, 0.002)  # x[8:] read by nothing
        opt = PGRC(np.full(n, 0.3), np.full(n, 0.05), np.ones(n, bool), np.random.default_rng(seed),
                   eta=1.0, relevance_rule="evidence")
        run(opt, f, 12)
        frozen_none += int((~opt.active[8:]).sum())
        frozen_strong += int((~opt.active[:8]).sum())
    assert frozen_strong == 0
    assert frozen_none >= 0.6 * 5 * 8


def test_frozen_parameters_are_probed_but_not_stepped_and_come_back_when_they_matter():
    n = 16
    phase = {"late": False}
    noise = np.random.default_rng(7)

    def f(x):
        late = 2.0 * x[15] if phase["late"] else 0.0  # x[15] starts to matter later
        return -float(np.sum((x[:8] - 0.9) ** 2)) + late + noise.normal(0, 0.002)

    opt = PGRC(np.full(n, 0.3), np.full(n, 0.05), np.ones(n, bool), np.random.default_rng(8),
               eta=1.0, relevance_rule="evidence")
    run(opt, f, 10)
    assert not opt.active[15]
    before = opt.x[15]
    pts = np.asarray(opt.ask())
    assert len(set(np.round(pts[:, 15], 6))) > 1  # probed: the policies still perturb it
    opt.tell(pts, [f(x) for x in pts])
    assert opt.x[15] == before  # not stepped
    phase["late"] = True
    readmitted = []
    for _ in range(8):
        pts = opt.ask()
        opt.tell(pts, [f(x) for x in pts])
        readmitted += opt.readmitted
    assert 15 in readmitted and opt.active[15]


def test_step_length_per_active_parameter_is_kept_when_parameters_are_frozen():
    opt = PGRC(np.full(4, 0.5), np.full(4, 0.05), np.ones(4, bool), np.random.default_rng(9), eta=2.0,
               policies_factor=10, relevance_rule="evidence")
    opt.active = np.array([True, False, False, False])
    x = opt.x.copy()
    pts = opt.ask()
    opt.tell(pts, [p[0] for p in pts])
    assert opt.x[0] - x[0] == pytest.approx(2.0 * 0.05 * math.sqrt(1 / 4))  # η·ε·√(|J|/k)
    paper = PGRC(np.full(4, 0.5), np.full(4, 0.05), np.ones(4, bool), np.random.default_rng(9), eta=2.0,
                 policies_factor=10, relevance_rule="evidence", relevance_step="paper")
    paper.active = np.array([True, False, False, False])
    pts = paper.ask()
    paper.tell(pts, [p[0] for p in pts])
    assert paper.x[0] - 0.5 == pytest.approx(2.0 * 0.05)


@pytest.mark.parametrize("kwargs, key", [
    ({"relevance_ratio": 1.0}, "algorithm.relevance_ratio"),
    ({"relevance_window": 0}, "algorithm.relevance_window"),
    ({"relevance_window": 17}, "algorithm.relevance_window"),
    ({"relevance_step": "x"}, "algorithm.relevance_step"),
    ({"relevance_policies": "x"}, "algorithm.relevance_policies"),
    ({"relevance_decision": "x"}, "algorithm.relevance_decision"),
])
def test_bad_relevance_options_fail_naming_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        PGRC(np.full(2, 0.5), np.full(2, 0.1), np.ones(2, bool), np.random.default_rng(0),
             relevance_rule="evidence", **kwargs)


def test_a_window_longer_than_the_widening_limit_pools_that_many_iterations():
    """relevance_window up to 16 (the whole session at the paper's budget): the history keeps as
    many iterations as the window asks for; the default window's widening still stops at 8."""
    rng = np.random.default_rng(3)
    long = PGRC(np.full(6, 0.5), np.full(6, 0.1), np.ones(6, bool), rng, relevance_rule="evidence",
                relevance_window=12, policies_factor=2)
    short = PGRC(np.full(6, 0.5), np.full(6, 0.1), np.ones(6, bool), np.random.default_rng(3),
                 relevance_rule="evidence", policies_factor=2)
    for opt in (long, short):
        for _ in range(14):
            pts = opt.ask()
            opt.tell(pts, [float(p[0] - p[1]) for p in pts])
    assert len(long._history) == 12 and len(short._history) == 8


def test_landscape_bench_runs_in_smoke_mode(capsys, tmp_path):
    """experiments/bench_landscapes.py end to end on one landscape and two seeds (real optimizers)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "experiments" / "bench_landscapes.py"
    spec = importlib.util.spec_from_file_location("bench_landscapes", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.main(["--seeds", "2", "--landscapes", "sep50-far", "--rows", "pg", "pgrc", "oracle",
                       "cma-0.1", "random", "pgrc-session", "--write", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| pgrc |" in out and "| cma-0.1 |" in out and "## Targets" in out
    frontier = out.split("## Relevance rules: what they freeze and what it costs", 1)[1]
    assert "| pgrc-session | " in frontier and "| pgrc | " in frontier  # each rule's freezing and cost
    doc = (tmp_path / "learning.md").read_text()
    assert sum(line.startswith("| oracle | 0.") for line in doc.splitlines()) == 1  # its row, once
    assert "σ0 sweep" in doc
    assert (tmp_path / "landscapes_curves.png").stat().st_size > 10_000
