"""PG-RC (Cherubini et al. 2010): PG with parameter relevance — the optimizer of pgrc's name, beside
PG (pgrc/optimizers/, which holds the ask/tell protocol every optimizer implements).

Symbols as in pgrc/optimizers/; the relevance rules themselves (pure functions of arrays) are in
pgrc/optimizers/relevance.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from pgrc.optimizers import relevance
from pgrc.optimizers.pg import PG
from pgrc.optimizers.protocol import check
from pgrc.options import option

RELEVANCE_MAX_WINDOW = 16  # evidence rule: the most iterations a window may pool
RELEVANCE_WIDEN = 8  # the most iterations the default window widens to when it has too few policies


class PGRC(PG):
    """PG with parameter relevance (Fig. 1, lines 16–18).

    ``relevance_rule="paper"``: R_j = | Σ_t λ^(i−t) g_j^t / Σ_t λ^(i−t) | over the iterations
    t ≤ i in which j was active, on the unit direction g. After ``relevance_warmup`` iterations,
    a parameter with R_j ≤ T_r leaves the active set for good.

    ``relevance_rule="evidence"`` (pgrc's own, beyond the paper; ``pgrc.optimizers.relevance`` has the math
    and docs/algorithm.md, "Relevance: pgrc's rule", the reasons and the measurements):

    - the policies' fitnesses of the last ``relevance_window`` iterations (more when they are too
      few) are regressed on the perturbation signs of every perturbed parameter at once, one
      intercept per iteration: pooled slopes b_j ± se_j, with the other parameters' interference
      removed, and a curvature t per parameter;
    - ``relevance_decision="relative"`` (default): with z = ``relevance_confidence`` (2), an active j
      is frozen when |b_j| + z·se_j < κ·max_i(|b_i| − z·se_i) (κ = ``relevance_ratio``, 0.3) and its
      curvature shows no optimum; a frozen j is re-admitted when |b_j| − z·se_j ≥ κ·max_i(|b_i| − z·se_i).
      ``"chi2"``: freeze on the absolute level R_j = (t_lin² + t_curv²)/2 ≤ ``evidence_threshold``,
      keep for good at ≥ ``evidence_keep``, re-admit at ≥ ``evidence_readmit``;
    - ``relevance_probe``: frozen parameters are still perturbed by the policies (not stepped; no
      extra evaluation), so their evidence keeps coming and re-admission is possible;
    - ``relevance_policies="all"``: p stays max(2, round(Λ·k)) for the session's k, so the policies
      freed by freezing are spent on repeats ("active": the paper's Λ·|J|);
    - ``relevance_step="parameter"``: the step length is η·ε·√(|J|/k), so each active parameter
      moves as far per step as before any freezing ("paper": η·ε whatever |J|).

    R_j in the step records is (t_lin² + t_curv²)/2, about 1 for a parameter with no effect.
    Contiguity is the learner's business (it spans sessions).
    """

    name = "pgrc"
    MAX_WINDOW = RELEVANCE_WIDEN

    @dataclass
    class Options(PG.Options):
        relevance_threshold: float = option(0.03, "T_r on the unit gradient (paper 0.03): the paper rule's "
                                            "threshold", low=0, high=1, high_open=True)
        forgetting: float = option(0.8, "λ, the relevance forgetting factor (paper 0.8)", low=0, high=1,
                                   low_open=True, high_open=True)
        relevance_warmup: Optional[int] = option(None, "iterations before relevance may freeze", low=0, high=1000,
                                                 integer=True, none="0")
        relevance_rule: str = option("evidence", "evidence (pgrc's, docs/algorithm.md) | paper (T_r on the unit "
                                     "gradient)", choices=("paper", "evidence"))
        relevance_decision: str = option("relative", "the evidence rule's decision: relative (κ of the largest "
                                         "effect) | chi2 (absolute)", choices=("relative", "chi2"))
        relevance_ratio: float = option(0.3, "κ: freeze what is surely below κ of the largest vouched-for slope",
                                        low=0, high=1, low_open=True, high_open=True)
        relevance_confidence: float = option(2.0, "z of the relative decision's bounds |b_j| ± z·se_j", low=0,
                                             high=10, low_open=True)
        relevance_window: int = option(3, "iterations pooled by the evidence regression (more when too few "
                                       "policies)", low=1, high=RELEVANCE_MAX_WINDOW, integer=True)
        relevance_probe: bool = option(True, "frozen parameters are still perturbed (not stepped): re-admission")
        relevance_policies: str = option("all", "p from all k (freed policies spent on repeats) | active (the "
                                         "paper's Λ·|J|)", choices=("all", "active"))
        relevance_step: str = option("parameter", "step η·ε·√(|J|/k): the per-parameter length kept | paper (η·ε)",
                                     choices=("parameter", "paper"))
        evidence_threshold: float = option(0.5, "chi2 decision: freeze when R_j ≤ this (1 = the no-effect level)",
                                           low=0, high=10, low_open=True)
        evidence_keep: float = option(4.6, "chi2 decision: keep for good when R_j ≥ this; > evidence_threshold",
                                      low=0, low_open=True)
        evidence_readmit: float = option(6.9, "chi2 decision: re-admit a frozen parameter when R_j ≥ this; > "
                                         "evidence_threshold", low=0, low_open=True)
        # pgrc's rule, what can be known exactly (docs/algorithm.md, "What has no effect, exactly"):
        relevance_unread: bool = option(True, "freeze a parameter no experiment of the session read")
        relevance_inert: bool = option(True, "common random numbers: freeze one whose perturbation changes no "
                                       "experiment")
        inert_share: float = option(0.1, "the share of a session's budget inert probes may use", low=0, high=0.5,
                                    low_open=True)
        inert_recheck: int = option(5, "iterations between re-checks of the inert parameters (0 = never)", low=0,
                                    high=1000, integer=True)
        relevance_transfer: bool = option(True, "start.from=RUN_DIR: start with that run's frozen set")
        # pgrc's step is adaptive (PG's default: fixed): with what has no effect excluded, PG's fixed step
        # jitters wider around the optimum (docs/algorithm.md, "The step"); the paper's rule keeps it fixed
        step_rule: str = option("adaptive", "the step's length η·ε: adaptive (pgrc's default: a multiplier m of η "
                                "within [step_min, step_max]) | fixed (PG's, the paper's)", choices=("fixed", "adaptive"))
        # T_c on C = 1/(1 + d), d in normalized units; null = contiguity off. The paper's 0.002 was in raw
        # units; C > 0.75 ⇔ d < 1/3 ≈ one step (η·ε = 0.3): sessions within one step are contiguous.
        contiguity_threshold: Optional[float] = option(0.75, "T_c on C = 1/(1+d), d in normalized units", low=0,
                                                       high=1, low_open=True, none="contiguity off")

        def __post_init__(self) -> None:
            super().__post_init__()  # every field against its bounds, then PG's rules across fields
            # across fields, in code: the chi2 decision's keep and re-admit levels lie above its freeze level
            check(self.evidence_keep > self.evidence_threshold, "evidence_keep", self.evidence_keep,
                  f"must be > evidence_threshold={self.evidence_threshold}")
            check(self.evidence_readmit > self.evidence_threshold, "evidence_readmit", self.evidence_readmit,
                  f"must be > evidence_threshold={self.evidence_threshold}")

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        o = self.options
        self.relevance_threshold = float(o.relevance_threshold)  # T_r
        self.forgetting = float(o.forgetting)  # λ
        self.relevance_warmup = int(o.relevance_warmup or 0)
        self.relevance_rule = o.relevance_rule
        self.contiguity_threshold = o.contiguity_threshold
        self._num = np.zeros(self.x.size)  # Σ λ^(i−t) g_j^t (paper rule)
        self._den = np.zeros(self.x.size)  # Σ λ^(i−t)
        # evidence rule (pgrc.optimizers.relevance)
        self._thresholds = relevance.Thresholds(2 * float(o.evidence_threshold), 2 * float(o.evidence_keep),
                                                2 * float(o.evidence_readmit))
        self._kept = np.zeros(self.x.size, bool)  # chi2 decision: shown relevant, never frozen again
        self._history: list[tuple[np.ndarray, np.ndarray]] = []  # (signs, fitness) of recent iterations
        self.readmitted: list[int] = []  # the parameters the last tell() re-admitted
        # parameters the learner showed to have no effect (unread, inert): neither stepped nor perturbed
        self._excluded = np.zeros(self.x.size, bool)
        if self._evidence_rule:
            self.exact_relevance = frozenset(k for k, on in (("unread", o.relevance_unread), ("inert", o.relevance_inert),
                                                             ("transfer", o.relevance_transfer)) if on)

    @property
    def _evidence_rule(self) -> bool:
        return self.relevance_rule == "evidence"

    @property
    def _learnable(self) -> np.ndarray:
        """The session's parameters less those excluded as having no effect: the k of the evidence rule."""
        return self.learn & ~self._excluded

    def exclude(self, indices: list[int]) -> None:
        """Exact relevance: these parameters have no effect (``pgrc.learning.exact``); they leave the active set
        and are no longer perturbed, and p and the step scale count without them."""
        idx = [int(j) for j in indices if self.learn[int(j)]]
        self._excluded[idx] = True
        self.active = self.active & ~self._excluded

    def include(self, indices: list[int]) -> None:
        """Exact relevance: these excluded parameters are read or in effect again: active again."""
        idx = [int(j) for j in indices if self._excluded[int(j)]]
        self._excluded[idx] = False
        active = self.active.copy()
        active[idx] = True
        self.active = active

    def num_policies(self) -> int:
        """p = max(2, round(Λ·|J|)); with the evidence rule's ``relevance_policies="all"``, |J| is
        the session's learned count (less what was excluded as having no effect): the policies
        freed by freezing are spent on repeats."""
        if self._evidence_rule and self.options.relevance_policies == "all" and self.active.any():
            return max(2, int(round(self.policies_factor * int(self._learnable.sum()))))
        return super().num_policies()

    def ask(self) -> list[np.ndarray]:
        """PG's policies; with the evidence rule's probe, frozen parameters are perturbed too."""
        points = super().ask()
        shadow = self._learnable & ~self.active
        if self._evidence_rule and self.options.relevance_probe and shadow.any() and points:
            idx = np.flatnonzero(shadow)
            self._pending[:, idx] = self.rng.integers(-1, 2, size=(self._pending.shape[0], idx.size))
            points = [np.clip(self.x + s * self.eps, 0.0, 1.0) for s in self._pending]
        return points

    def _step(self, A: np.ndarray) -> np.ndarray:
        """PG's step; with the evidence rule's ``relevance_step="parameter"`` its length is scaled
        by √(|J|/k), so each active parameter moves as far per step as when none was frozen."""
        if not self._evidence_rule or self.options.relevance_step != "parameter":
            return super()._step(A)
        eta = self.eta
        self.eta = eta * math.sqrt(self.active.sum() / max(1, int(self.learn.sum())))
        try:
            return super()._step(A)
        finally:
            self.eta = eta

    def _update_relevance(self, g: np.ndarray, signs: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[int]]:
        if self._evidence_rule:
            return self._update_evidence(signs, f)
        act = self.active
        self._num[act] = self.forgetting * self._num[act] + g[act]
        self._den[act] = self.forgetting * self._den[act] + 1.0
        with np.errstate(invalid="ignore", divide="ignore"):
            R = np.where(self._den > 0, np.abs(self._num / self._den), np.nan)
        frozen: list[int] = []
        if self.iteration > self.relevance_warmup:
            drop = act & (R <= self.relevance_threshold)
            frozen = [int(j) for j in np.flatnonzero(drop)]
            self.active = act & ~drop
        return R, frozen

    def _update_evidence(self, signs: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[int]]:
        """pgrc's rule (``pgrc.optimizers.relevance``): pooled evidence over a window, then the decision."""
        self.readmitted = []
        self._history.append((signs.copy(), f.copy()))
        del self._history[:-max(self.MAX_WINDOW, int(self.options.relevance_window))]
        ev = None
        for w in range(min(int(self.options.relevance_window), len(self._history)), len(self._history) + 1):
            ev = relevance.pooled_evidence([s for s, _ in self._history[-w:]], [v for _, v in self._history[-w:]])
            if ev is not None:
                break
        if ev is None:
            return np.full(self.x.size, np.nan), []
        frozen: list[int] = []
        if self.iteration > self.relevance_warmup and self.options.relevance_decision == "relative":
            self.active, frozen, self.readmitted = relevance.decide_relative(
                ev, self.active, self._learnable, float(self.options.relevance_ratio),
                z=float(self.options.relevance_confidence))
        elif self.iteration > self.relevance_warmup:
            self.active, self._kept, frozen, self.readmitted = relevance.decide(
                ev.E, self.active, self._learnable, self._kept, self._thresholds)
        return ev.level, frozen


class PGRCPaper(PGRC):
    """PG-RC exactly as the paper gives it (Cherubini et al. 2010, Fig. 1 and §5), ``algorithm=pgrc_paper``:
    a parameter leaves the active set for good when its relevance R_j = |λ-weighted mean of g_j| on the
    unit gradient falls to T_r = 0.03, from the first iteration on, and the step is the paper's fixed
    η·ε. ``algorithm=pgrc`` (``PGRC``'s defaults) differs in the relevance test and in its adaptive
    step. Its own name keeps its runs apart from pgrc's (a sweep's directories named by
    ``${algorithm.name}``)."""

    name = "pgrc_paper"

    @dataclass
    class Options(PGRC.Options):
        relevance_rule: str = "paper"
        relevance_warmup: Optional[int] = 0
        step_rule: str = "fixed"
