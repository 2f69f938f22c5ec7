"""pgrc's relevance rule: pooled evidence of an effect, a relative decision, re-admission.

The paper's relevance R_j = |λ-weighted mean of the unit gradient's j-th component| (Cherubini et
al. 2010, §4) mixes two things: whether θ_j matters, and whether its finite difference happened
to agree in sign from one iteration to the next. One noisy or zeroed component, or a parameter
already at its optimum, looks irrelevant; a parameter with no effect looks relevant as long as
the other parameters' perturbations leak into its finite difference (with p ≈ 0.7·k policies
they do: most of a component's spread is the other parameters, not the noise).

This module asks instead, per parameter, *is there any evidence that the fitness depends on θ_j*,
from all the policies of the last few iterations at once (docs/algorithm.md, "Relevance:
pgrc's rule"):

1. **Scores.** Within each iteration the policies' fitnesses are centred on their median and
   clipped to ±4 robust standard deviations (``robust_centred``): a far-off experiment (a fall,
   a lost ball) cannot swamp the regression, and the level of each iteration's center goes.
2. **Pooled regression** (``pooled_evidence``). Over a window of iterations, the scores are
   regressed on the perturbation signs s_mj ∈ {−1, 0, +1} of *every* perturbed parameter at
   once, with one intercept per iteration: slopes b_j ± se_j. Fitting all slopes jointly removes
   the other parameters' perturbations from each slope's error (the interference that dominates
   the paper's per-parameter differences). The residuals are then regressed, per parameter, on
   s_mj² (the curvature: a parameter at its optimum has no slope, but its ±ε policies score lower
   than its 0 policies).
3. **Evidence.** E_j = t_lin,j² + t_curv,j². With no effect E_j is about χ²₂ (mean 2) whatever the
   other parameters do; ``Evidence.level`` = E_j / 2 (mean 1 with no effect) is what PG-RC
   reports as R_j.
4. **Decision, relative** (``decide_relative``, pgrc's default): with the reference
   r = max_j (|b_j| − z·se_j), the largest effect the window vouches for (z = 2 by default, PG-RC's
   ``relevance_confidence``), an active parameter is frozen when |b_j| + z·se_j < κ·r (its effect
   is surely below κ of the largest) and its curvature shows no optimum; a frozen one is
   re-admitted when |b_j| − z·se_j ≥ κ·r. PG steps along A/|A|, so
   a parameter whose slope is below κ of the largest takes at most about a κ share of a step.
   Nothing is decided before some effect is vouched for (r > 0).
5. **Decision, absolute** (``decide``, an alternative measured in docs/learning.md): χ²₂ levels
   c = −2·ln(1 − q) — freeze at E_j ≤ c(q_freeze), keep for good at E_j ≥ c(q_keep), re-admit at
   E_j ≥ c(q_readmit). It freezes far more effective parameters: early in a session, or near the
   optimum, a parameter that matters has little evidence either.

Frozen parameters are still perturbed by the policies (PG-RC's ``relevance_probe``), for free, so
their evidence keeps coming and a parameter that only starts to matter later returns.

Everything here is a pure function of arrays; ``pgrc.optimizers.pg_rc.PGRC`` keeps the window and the
masks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def chi2_2_quantile(q: float) -> float:
    """The q-quantile of χ² with 2 degrees of freedom: −2·ln(1 − q)."""
    return float(-2.0 * np.log1p(-q))


def robust_centred(f: np.ndarray, clip: float = 4.0) -> np.ndarray:
    """``f`` minus its median, clipped to ±``clip`` robust standard deviations (1.4826·MAD), then
    centred: one wild experiment (a fall, a lost ball) cannot swamp the regression."""
    f = np.asarray(f, float)
    if f.size < 2:
        return np.zeros(f.size)
    d = f - np.median(f)
    mad = 1.4826 * float(np.median(np.abs(d)))
    if mad > 0:
        d = np.clip(d, -clip * mad, clip * mad)
    return d - d.mean()


@dataclass
class Evidence:
    """Per-parameter statistics of one window (nan where a parameter was never perturbed)."""

    t_lin: np.ndarray
    t_curv: np.ndarray
    dof: int
    slope: np.ndarray | None = None  # b_j, the pooled slope per ε (score units)
    se: np.ndarray | None = None  # its standard error

    @property
    def E(self) -> np.ndarray:
        """E_j = t_lin² + t_curv² (about χ²₂ with no effect)."""
        return self.t_lin**2 + self.t_curv**2

    @property
    def level(self) -> np.ndarray:
        """E_j / 2: about 1 with no effect."""
        return self.E / 2.0


def pooled_evidence(signs: list[np.ndarray], fitness: list[np.ndarray], min_dof: int = 6) -> Evidence | None:
    """Evidence of an effect of each parameter over a window of iterations.

    :param signs: per iteration, the (p_t, n) perturbation signs in {−1, 0, 1}.
    :param fitness: per iteration, the p_t fitnesses of those policies.
    :param min_dof: residual degrees of freedom needed to answer; None below it.
    """
    if not signs:
        return None
    n = signs[0].shape[1]
    S = np.concatenate([np.asarray(s, float) for s in signs])
    y = np.concatenate([robust_centred(f) for f in fitness])
    cols = np.flatnonzero(np.any(S != 0, axis=0))
    blocks = np.concatenate([np.full(len(f), t) for t, f in enumerate(fitness)])
    W = len(signs)
    dof = S.shape[0] - cols.size - W
    if dof < min_dof or cols.size == 0:
        return None
    X = _demean(S[:, cols], blocks, W)
    Q = _demean(S[:, cols] ** 2, blocks, W)
    y = _demean(y[:, None], blocks, W)[:, 0]
    XtX = X.T @ X
    inv = np.linalg.pinv(XtX)
    b = inv @ (X.T @ y)
    r = y - X @ b
    s2 = float(r @ r) / dof
    t_lin = np.full(n, np.nan)
    t_curv = np.full(n, np.nan)
    if s2 <= 0.0:  # a perfect fit: every perturbed parameter with a slope is relevant
        t_lin[cols] = np.where(np.abs(b) > 0, np.inf, 0.0)
        t_curv[cols] = 0.0
        slope, zero = np.full(n, np.nan), np.full(n, np.nan)
        slope[cols], zero[cols] = b, 0.0
        return Evidence(t_lin, t_curv, dof, slope, zero)
    se = np.sqrt(np.maximum(np.diag(inv), 0.0) * s2)
    slope = np.full(n, np.nan)
    slope_se = np.full(n, np.nan)
    slope[cols], slope_se[cols] = b, se
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lin[cols] = np.where(se > 0, b / se, 0.0)
        qq = np.einsum("ij,ij->j", Q, Q)
        qr = Q.T @ r
        safe = np.where(qq > 0, qq, 1.0)
        # the residual variance without j's own curvature (else a strong optimum hides itself)
        s2_j = np.maximum(float(r @ r) - qr**2 / safe, 1e-300) / max(dof - 1, 1)
        t_curv[cols] = np.where(qq > 0, (qr / safe) / np.sqrt(s2_j / safe), 0.0)
    return Evidence(t_lin, t_curv, dof, slope, slope_se)


def _demean(A: np.ndarray, blocks: np.ndarray, W: int) -> np.ndarray:
    """Subtract each iteration's column means (the per-iteration intercepts)."""
    counts = np.bincount(blocks, minlength=W).astype(float)
    means = np.zeros((W, A.shape[1]))
    np.add.at(means, blocks, A)
    means /= np.maximum(counts, 1.0)[:, None]
    return A - means[blocks]


@dataclass(frozen=True)
class Thresholds:
    """χ²₂ levels of the three decisions (see the module docstring)."""

    freeze: float  # E ≤ this: freeze an active parameter
    keep: float  # E ≥ this: keep an active parameter for good
    readmit: float  # E ≥ this: re-admit a frozen one


def decide(E: np.ndarray, active: np.ndarray, learnable: np.ndarray, kept: np.ndarray,
           th: Thresholds) -> tuple[np.ndarray, np.ndarray, list[int], list[int]]:
    """One sequential step: the new active and kept masks, the frozen and re-admitted indices.

    nan evidence (a parameter the window did not perturb) decides nothing.
    """
    E = np.asarray(E, float)
    known = ~np.isnan(E)  # +inf (a perfect fit) is evidence
    open_ = active & ~kept & known
    keep_now = open_ & (E >= th.keep)
    freeze = open_ & ~keep_now & (E <= th.freeze)
    readmit = learnable & ~active & known & (E >= th.readmit)
    new_active = (active & ~freeze) | readmit
    new_kept = kept | keep_now | readmit
    return new_active, new_kept, [int(j) for j in np.flatnonzero(freeze)], [int(j) for j in np.flatnonzero(readmit)]


def decide_relative(ev: Evidence, active: np.ndarray, learnable: np.ndarray, kappa: float, z: float = 1.0,
                    curvature: float = 2.0) -> tuple[np.ndarray, list[int], list[int]]:
    """pgrc's decision: freeze what surely matters little *relative to what surely matters*.

    With b_j ± z·se_j the pooled slopes, the reference is r = max_j (|b_j| − z·se_j) over the
    active parameters (the largest effect the window can vouch for). An active j is frozen when
    its upper bound |b_j| + z·se_j < κ·r and its curvature shows no optimum (|t_curv| < ``curvature``);
    a frozen j is re-admitted when its lower bound |b_j| − z·se_j ≥ κ·r. PG steps along A/|A|,
    so a parameter whose slope is below κ of the largest gets at most a κ share of a step: freezing
    it costs little, and the step it no longer takes goes to the parameters that matter.
    Until some effect is vouched for (r ≤ 0), nothing is decided.
    Returns the new active mask, the frozen and the re-admitted indices.
    """
    b, se = np.abs(ev.slope), ev.se
    known = np.isfinite(b) & np.isfinite(se)
    lo = np.where(known, b - z * np.where(known, se, 0.0), -np.inf)
    hi = np.where(known, b + z * np.where(known, se, 0.0), np.inf)
    ref = np.max(lo[active & known]) if (active & known).any() else -np.inf
    if not ref > 0:
        return active.copy(), [], []
    curv_ok = ~(np.abs(np.nan_to_num(ev.t_curv, nan=np.inf)) >= curvature)
    freeze = active & known & (hi < kappa * ref) & curv_ok
    readmit = learnable & ~active & known & (lo >= kappa * ref)
    new_active = (active & ~freeze) | readmit
    return new_active, [int(j) for j in np.flatnonzero(freeze)], [int(j) for j in np.flatnonzero(readmit)]
