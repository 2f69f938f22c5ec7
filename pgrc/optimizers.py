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

    ``relevance_rule="evidence"`` (pgrc's own, beyond the paper): the paper's R_j cannot tell a
    parameter with no effect from one whose g_j was zeroed this iteration by noise, by the
    "0-group wins" rule or by the interference of the other perturbed parameters. The evidence
    rule asks instead whether the policies' fitness depends on θ_j at all. Per iteration, with s
    the standard deviation of the p policy fitnesses (which includes the other parameters'
    effects and the noise):

        z_lin  = (F̄+ − F̄−) / (s·√(1/n+ + 1/n−))                      slope
        z_curv = (F̄0 − (F̄+ + F̄−)/2) / (s·√(1/n0 + 1/4n+ + 1/4n−))   curvature (an optimum)

    Under "no effect" each z is about N(0, 1), so e_j = (z_lin² + z_curv²)/df has mean 1. R_j is
    the λ-weighted mean of e_j, and j is frozen when R_j ≤ ``evidence_threshold`` after
    ``relevance_warmup`` iterations (default for this rule: 3). A parameter at its optimum keeps
    a curvature signal, and a noisy iteration is averaged out, instead of freezing the parameter.
    Contiguity is the learner's business (it spans sessions).
    """

    name = "pgrc"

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
        evidence_threshold: float = 1.0,
    ) -> None:
        super().__init__(x0, eps, learn, rng, eta, policies_factor)
        if relevance_rule not in ("paper", "evidence"):
            raise ConfigError(f"algorithm.relevance_rule={relevance_rule!r} is invalid; valid: paper, evidence")
        if not evidence_threshold > 0:
            raise ConfigError(f"algorithm.evidence_threshold={evidence_threshold} must be > 0 (1 = no-effect level)")
        if relevance_warmup is None:
            relevance_warmup = 0 if relevance_rule == "paper" else 3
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
        self._num = np.zeros(self.x.size)  # Σ λ^(i−t) g_j^t  (or e_j^t for the evidence rule)
        self._den = np.zeros(self.x.size)  # Σ λ^(i−t)

    def _update_relevance(self, g: np.ndarray, signs: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[int]]:
        act = self.active
        value = g if self.relevance_rule == "paper" else self._evidence(signs, f)
        self._num[act] = self.forgetting * self._num[act] + value[act]
        self._den[act] = self.forgetting * self._den[act] + 1.0
        with np.errstate(invalid="ignore", divide="ignore"):
            R = np.where(self._den > 0, np.abs(self._num / self._den), np.nan)
        threshold = self.relevance_threshold if self.relevance_rule == "paper" else self.evidence_threshold
        frozen: list[int] = []
        if self.iteration > self.relevance_warmup:
            drop = act & (R <= threshold)
            frozen = [int(j) for j in np.flatnonzero(drop)]
            self.active = act & ~drop
        return R, frozen

    def _evidence(self, signs: np.ndarray, f: np.ndarray) -> np.ndarray:
        """e_j = (z_lin² + z_curv²)/df: about 1 when θ_j has no effect on the fitness."""
        e = np.zeros(self.x.size)
        s = float(np.std(f, ddof=1)) if f.size > 1 else 0.0
        if s == 0.0:
            return e  # every policy scored the same: no evidence of any effect
        for j in np.flatnonzero(self.active):
            col = signs[:, j]
            plus, zero, minus = f[col == 1], f[col == 0], f[col == -1]
            if plus.size == 0 or minus.size == 0:
                e[j] = 1.0  # no information this iteration: count it as the no-effect level
                continue
            z2 = ((plus.mean() - minus.mean()) / (s * np.sqrt(1 / plus.size + 1 / minus.size))) ** 2
            df = 1
            if zero.size:
                curv = zero.mean() - 0.5 * (plus.mean() + minus.mean())
                z2 += (curv / (s * np.sqrt(1 / zero.size + 0.25 / plus.size + 0.25 / minus.size))) ** 2
                df = 2
            e[j] = z2 / df
        return e


OPTIMIZERS = {"pg": PG, "pgrc": PGRC}
