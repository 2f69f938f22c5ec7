"""The statistics pgrc and its studies (experiments/) share: Student t quantiles, the 95 %
interval of a mean, and the Wilcoxon signed-rank test of paired differences.

* ``t_quantile(p, df)``: Student's t quantile by the Cornish–Fisher expansion (no scipy); the
  race (``pgrc.learning.race``) tests with it at any confidence.
* ``t975(df)``: t_{0.975, df}, exact to 3 decimals (Student's table) for df = 1..30, the
  expansion beyond (within 0.001 there).
* ``half_ci95(d)``: the half-width of the 95 % interval of the mean of ``d``; ``mean_ci95(d)``
  the mean and that half-width; ``band(rows)`` both per column of a runs × points array.
* ``wilcoxon(d)``: the two-sided p-value of the signed-rank test of paired differences (scipy's
  when scipy is installed, else the normal approximation with the tie correction).
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

#: Student t quantiles t_{0.975, df} for df = 1..30.
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
        2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def t_quantile(p: float, df: int) -> float:
    """Student's t quantile (Cornish–Fisher expansion; within 1 % for df ≥ 3 at p ≤ 0.999)."""
    z = NormalDist().inv_cdf(p)
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2) \
        + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * df**3)


def t975(df: int) -> float:
    """t_{0.975, df}: the table for df ≤ 30, the expansion beyond."""
    if df < 1:
        raise ValueError(f"t975: df must be ≥ 1, not {df}")
    return T975[df - 1] if df <= len(T975) else t_quantile(0.975, df)


def half_ci95(d) -> float:
    """Half-width of the 95 % confidence interval (Student t) of the mean of ``d`` (nan for < 2 values)."""
    d = np.asarray(d, float)
    return t975(d.size - 1) * float(d.std(ddof=1)) / math.sqrt(d.size) if d.size > 1 else math.nan


def mean_ci95(d) -> tuple[float, float]:
    """(mean, half-width of its 95 % interval) of ``d``; (mean, nan) for one value, (nan, nan) for none."""
    d = np.asarray(d, float)
    return (float(d.mean()) if d.size else math.nan), float(half_ci95(d))


def band(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and the half-width of its 95 % confidence interval across runs (rows), per column;
    the half-width is 0 for a single run."""
    rows = np.asarray(rows, float)
    mean = rows.mean(axis=0)
    n = len(rows)
    if n < 2:
        return mean, np.zeros_like(mean)
    return mean, t975(n - 1) * rows.std(axis=0, ddof=1) / math.sqrt(n)


def wilcoxon(d) -> float:
    """Two-sided p-value of the Wilcoxon signed-rank test of paired differences d (zeros dropped)."""
    d = np.asarray(d, float)
    d = d[d != 0]
    n = d.size
    if n == 0:
        return 1.0
    try:
        from scipy.stats import wilcoxon as sw

        return float(sw(d).pvalue)
    except ImportError:  # normal approximation with the tie correction
        a = np.abs(d)
        order = np.argsort(a)
        ranks = np.empty(n)
        ranks[order] = np.arange(1, n + 1)
        _, inv, counts = np.unique(a, return_inverse=True, return_counts=True)
        ranks = (np.bincount(inv, weights=ranks) / counts)[inv]
        w = ranks[d > 0].sum()
        mu = n * (n + 1) / 4
        var = n * (n + 1) * (2 * n + 1) / 24 - np.sum(counts**3 - counts) / 48
        z = (w - mu) / math.sqrt(var) if var > 0 else 0.0
        return float(math.erfc(abs(z) / math.sqrt(2)))
