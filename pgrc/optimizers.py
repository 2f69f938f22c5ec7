"""Policy-gradient optimizers with an ask/tell interface: PG (Kohl & Stone 2004) and PG-RC.

The optimizers work in normalized coordinates u ∈ [0, 1]^n (``pgrc.params.ParameterSpace``) and
know nothing of strategies, budgets or layers: the learner (``pgrc.learner``) asks for a batch of
policies, has them evaluated, and tells the scores. Public ``ask``/``tell`` check inputs and keep
the books; the private methods do the math of the paper's Fig. 1.

Symbols (Cherubini et al. 2010, §4):
    ε_j   perturbation of parameter j (``eps``, normalized: paper ε_j = 0.1·Δ_j → 0.1)
    η     step size, in units of ε (paper η = 3): u_j ← u_j + η·ε_j·g_j
    Λ     policies per active parameter: p = max(2, round(Λ·k)) (paper Λ = 0.7)
    T_r   relevance threshold (paper 0.03)
    λ     forgetting factor of the relevance average (paper 0.8)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import relevance
from .errors import ConfigError


@dataclass
class Step:
    """What one ``tell`` did: the gradient estimate, the step, the relevance bookkeeping."""

    gradient: np.ndarray  # A_j (raw finite differences, 0 for inactive j)
    direction: np.ndarray  # g = A/|A| (unit vector, or zeros)
    relevance: np.ndarray  # R_j (nan where never active)
    active: np.ndarray  # bool mask after this step
    newly_frozen: list[int] = field(default_factory=list)


class PG:
    """Kohl & Stone's finite-difference policy gradient over a box in normalized coordinates.

    :param x0: start point, normalized (clipped to [0, 1]).
    :param eps: ε_j per parameter, normalized.
    :param learn: mask of the parameters this optimizer may move (the others stay fixed).
    :param rng: the generator that draws the perturbations.
    """

    name = "pg"

    def __init__(
        self,
        x0: np.ndarray,
        eps: np.ndarray,
        learn: np.ndarray,
        rng: np.random.Generator,
        eta: float = 3.0,
        policies_factor: float = 0.7,
    ) -> None:
        if not eta > 0:
            raise ConfigError(f"algorithm.eta={eta} must be > 0 (step size in units of ε; paper 3)")
        if not policies_factor > 0:
            raise ConfigError(f"algorithm.policies_factor={policies_factor} must be > 0 (Λ; paper 0.7)")
        self.x = np.clip(np.asarray(x0, float).copy(), 0.0, 1.0)
        self.eps = np.asarray(eps, float)
        self.active = np.asarray(learn, bool).copy()
        self.rng = rng
        self.eta = float(eta)  # η
        self.policies_factor = float(policies_factor)  # Λ
        self.iteration = 0
        self._pending: np.ndarray | None = None  # signs of the asked policies, (p, n) in {-1, 0, 1}

    # -- public ask/tell -----------------------------------------------------------------

    @property
    def converged(self) -> bool:
        """True when no parameter is active any more (PG-RC froze them all)."""
        return not self.active.any()

    def num_policies(self) -> int:
        """p = max(2, round(Λ·k)), k = number of active parameters (0 when converged)."""
        k = int(self.active.sum())
        return 0 if k == 0 else max(2, int(round(self.policies_factor * k)))

    def ask(self) -> list[np.ndarray]:
        """The p policies of the next iteration: x + ρ, ρ_j ∈ {−ε_j, 0, +ε_j} on active j."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice without tell()")
        p = self.num_policies()
        signs = np.zeros((p, self.x.size), dtype=np.int8)
        idx = np.flatnonzero(self.active)
        signs[:, idx] = self.rng.integers(-1, 2, size=(p, idx.size))
        self._pending = signs
        return [np.clip(self.x + s * self.eps, 0.0, 1.0) for s in signs]

    def tell(self, fitness: list[float] | np.ndarray) -> Step:
        """Score the asked policies; estimate the gradient and step (Fig. 1, lines 9–22)."""
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        signs, self._pending = self._pending, None
        f = np.asarray(fitness, float)
        if f.shape != (signs.shape[0],):
            raise ValueError(f"tell() needs {signs.shape[0]} fitness values, got {f.shape}")
        if not np.all(np.isfinite(f)):
            raise ValueError("tell() got a non-finite fitness; the evaluator must replace it by its penalty")
        self.iteration += 1
        gradient = self._gradient(signs, f)
        direction = self._step(gradient)
        relevance, frozen = self._update_relevance(direction, signs, f)
        return Step(gradient, direction, relevance, self.active.copy(), frozen)

    def set_center(self, x: np.ndarray) -> None:
        """Continue from another point (contiguity, Fig. 1 line 33); inactive parameters included."""
        self.x = np.clip(np.asarray(x, float).copy(), 0.0, 1.0)

    # -- the math ------------------------------------------------------------------------

    def _gradient(self, signs: np.ndarray, f: np.ndarray) -> np.ndarray:
        """A_j = F̄+ − F̄−, or 0 if the 0-group beats both or a ±ε group is empty (lines 10–15)."""
        A = np.zeros(self.x.size)
        for j in np.flatnonzero(self.active):
            col = signs[:, j]
            plus, zero, minus = f[col == 1], f[col == 0], f[col == -1]
            if plus.size == 0 or minus.size == 0:
                continue
            f_plus, f_minus = plus.mean(), minus.mean()
            if zero.size and zero.mean() > f_plus and zero.mean() > f_minus:
                continue  # the 0-group wins: stay
            A[j] = f_plus - f_minus
        return A

    def _step(self, A: np.ndarray) -> np.ndarray:
        """g = A/|A|; u_j ← u_j + η·ε_j·g_j, clipped to the box (lines 21–22)."""
        norm = float(np.linalg.norm(A))
        if norm == 0.0:
            return np.zeros_like(A)
        g = A / norm
        self.x = np.clip(self.x + self.eta * self.eps * g, 0.0, 1.0)
        return g

    def _update_relevance(self, g: np.ndarray, signs: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[int]]:
        """Plain PG keeps every parameter; PG-RC overrides this."""
        return np.full(self.x.size, np.nan), []


class PGRC(PG):
    """PG with parameter relevance (Fig. 1, lines 16–18).

    ``relevance_rule="paper"``: R_j = | Σ_t λ^(i−t) g_j^t / Σ_t λ^(i−t) | over the iterations
    t ≤ i in which j was active, on the unit direction g. After ``relevance_warmup`` iterations,
    a parameter with R_j ≤ T_r leaves the active set for good.

    ``relevance_rule="evidence"`` (pgrc's own, beyond the paper; ``pgrc.relevance`` has the math
    and docs/algorithm.md, "Relevance: pgrc's rule", the reasons and the measurements):

    - the policies' fitnesses of the last ``relevance_window`` iterations (more when they are too
      few) are regressed on the perturbation signs of every perturbed parameter at once, one
      intercept per iteration: pooled slopes b_j ± se_j, with the other parameters' interference
      removed, and a curvature t per parameter;
    - ``relevance_decision="relative"`` (default): an active j is frozen when
      |b_j| + se_j < κ·max_i(|b_i| − se_i) (κ = ``relevance_ratio``, 0.3) and its curvature shows no
      optimum; a frozen j is re-admitted when |b_j| − se_j ≥ κ·max_i(|b_i| − se_i).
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
    MAX_WINDOW = 8  # evidence rule: the most iterations a window may pool

    def __init__(
        self,
        x0: np.ndarray,
        eps: np.ndarray,
        learn: np.ndarray,
        rng: np.random.Generator,
        eta: float = 3.0,
        policies_factor: float = 0.7,
        relevance_threshold: float = 0.03,
        forgetting: float = 0.8,
        relevance_warmup: int | None = None,
        relevance_rule: str = "paper",
        evidence_threshold: float = 1.6,
        evidence_keep: float = 5.3,
        evidence_readmit: float = 6.9,
        relevance_window: int = 3,
        relevance_probe: bool = True,
        relevance_step: str = "parameter",
        relevance_policies: str = "all",
        relevance_decision: str = "relative",
        relevance_ratio: float = 0.3,
    ) -> None:
        super().__init__(x0, eps, learn, rng, eta, policies_factor)
        if relevance_rule not in ("paper", "evidence"):
            raise ConfigError(f"algorithm.relevance_rule={relevance_rule!r} is invalid; valid: paper, evidence")
        if not evidence_threshold > 0:
            raise ConfigError(f"algorithm.evidence_threshold={evidence_threshold} must be > 0 (1 = no-effect level)")
        if not evidence_keep > evidence_threshold:
            raise ConfigError(f"algorithm.evidence_keep={evidence_keep} must be > evidence_threshold={evidence_threshold}")
        if not evidence_readmit > evidence_threshold:
            raise ConfigError(
                f"algorithm.evidence_readmit={evidence_readmit} must be > evidence_threshold={evidence_threshold}")
        if int(relevance_window) != relevance_window or relevance_window < 1:
            raise ConfigError(f"algorithm.relevance_window={relevance_window} must be an integer ≥ 1 (iterations)")
        if relevance_step not in ("parameter", "paper"):
            raise ConfigError(f"algorithm.relevance_step={relevance_step!r} is invalid; valid: parameter, paper")
        if relevance_policies not in ("active", "all"):
            raise ConfigError(f"algorithm.relevance_policies={relevance_policies!r} is invalid; valid: active, all")
        if relevance_decision not in ("relative", "chi2"):
            raise ConfigError(f"algorithm.relevance_decision={relevance_decision!r} is invalid; valid: relative, chi2")
        if not 0 < relevance_ratio < 1:
            raise ConfigError(f"algorithm.relevance_ratio={relevance_ratio} must be in (0, 1) (κ; default 0.3)")
        if relevance_warmup is None:
            relevance_warmup = 0  # the evidence rule waits for enough policies on its own
        if not 0 <= relevance_threshold < 1:
            raise ConfigError(
                f"algorithm.relevance_threshold={relevance_threshold} must be in [0, 1) "
                "(T_r on the unit gradient; paper 0.03)"
            )
        if not 0 < forgetting < 1:
            raise ConfigError(f"algorithm.forgetting={forgetting} must be in (0, 1) (λ; paper 0.8)")
        if int(relevance_warmup) != relevance_warmup or relevance_warmup < 0:
            raise ConfigError(f"algorithm.relevance_warmup={relevance_warmup} must be an integer ≥ 0")
        self.relevance_threshold = float(relevance_threshold)  # T_r
        self.forgetting = float(forgetting)  # λ
        self.relevance_warmup = int(relevance_warmup)
        self.relevance_rule = relevance_rule
        self.evidence_threshold = float(evidence_threshold)
        self.relevance_window = int(relevance_window)
        self.relevance_probe = bool(relevance_probe)
        self.relevance_step = relevance_step
        self.relevance_decision = relevance_decision
        self.relevance_ratio = float(relevance_ratio)
        self.relevance_policies = relevance_policies
        self._thresholds = relevance.Thresholds(2 * self.evidence_threshold, 2 * float(evidence_keep),
                                                2 * float(evidence_readmit))
        self._learnable = self.active.copy()
        self.readmitted: list[int] = []  # evidence rule: the parameters the last tell() re-admitted
        self._kept = np.zeros(self.x.size, bool)  # evidence rule: shown relevant, never frozen again
        self._history: list[tuple[np.ndarray, np.ndarray]] = []  # evidence rule: (signs, fitness) per iteration
        self._num = np.zeros(self.x.size)  # Σ λ^(i−t) g_j^t  (or e_j^t for the evidence rule)
        self._den = np.zeros(self.x.size)  # Σ λ^(i−t)

    def num_policies(self) -> int:
        """p = max(2, round(Λ·|J|)); with ``relevance_policies="all"`` (evidence rule) |J| is the
        session's learnable count: the policies freed by freezing are spent on repeats."""
        if self.relevance_rule == "evidence" and self.relevance_policies == "all" and self.active.any():
            return max(2, int(round(self.policies_factor * int(self._learnable.sum()))))
        return super().num_policies()

    def _step(self, A: np.ndarray) -> np.ndarray:
        """PG's step; with ``relevance_step="parameter"`` (evidence rule) its length is scaled by
        √(|J|/k), so each active parameter moves as far per step as when none was frozen."""
        if self.relevance_rule != "evidence" or self.relevance_step != "parameter":
            return super()._step(A)
        eta = self.eta
        self.eta = eta * np.sqrt(self.active.sum() / max(1, self._learnable.sum()))
        try:
            return super()._step(A)
        finally:
            self.eta = eta

    def ask(self) -> list[np.ndarray]:
        """PG's policies; with the evidence rule's probe, frozen parameters are perturbed too."""
        points = super().ask()
        shadow = self._learnable & ~self.active
        if self.relevance_rule == "evidence" and self.relevance_probe and shadow.any() and points:
            idx = np.flatnonzero(shadow)
            self._pending[:, idx] = self.rng.integers(-1, 2, size=(self._pending.shape[0], idx.size))
            points = [np.clip(self.x + s * self.eps, 0.0, 1.0) for s in self._pending]
        return points

    def _update_relevance(self, g: np.ndarray, signs: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[int]]:
        if self.relevance_rule == "evidence":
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
        """pgrc's rule (``pgrc.relevance``): pooled evidence over a window, sequential decisions."""
        self.readmitted = []
        self._history.append((signs.copy(), f.copy()))
        del self._history[:-self.MAX_WINDOW]
        ev = None
        for w in range(min(self.relevance_window, len(self._history)), len(self._history) + 1):
            ev = relevance.pooled_evidence([s for s, _ in self._history[-w:]], [v for _, v in self._history[-w:]])
            if ev is not None:
                break
        if ev is None:
            return np.full(self.x.size, np.nan), []
        frozen: list[int] = []
        if self.iteration > self.relevance_warmup and self.relevance_decision == "relative":
            self.active, frozen, self.readmitted = relevance.decide_relative(
                ev, self.active, self._learnable, self.relevance_ratio)
        elif self.iteration > self.relevance_warmup:
            self.active, self._kept, frozen, self.readmitted = relevance.decide(
                ev.E, self.active, self._learnable, self._kept, self._thresholds)
        return ev.level, frozen


OPTIMIZERS = {"pg": PG, "pgrc": PGRC}
