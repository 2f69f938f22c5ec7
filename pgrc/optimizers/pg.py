"""PG: Kohl & Stone's finite-difference policy gradient (2004), the optimizer PG-RC builds on
(pg_rc.py); the protocol it keeps is protocol.py, the symbols are those of Cherubini et al. (2010, §4):

    ε_j   perturbation of parameter j (``eps``, normalized: paper ε_j = 0.1·Δ_j → 0.1)
    η     step size, in units of ε (paper η = 3): u_j ← u_j + η·ε_j·g_j
    Λ     policies per active parameter: p = max(2, round(Λ·k)) (paper Λ = 0.7)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pgrc.optimizers.protocol import (
    BATCH,
    CENTER,
    FOREIGN,
    Optimizer,
    Step,
    check,
    told,
)
from pgrc.options import check_fields, option
from pgrc.params import FRACTION_MIN, STEP_MIN


class PG(Optimizer):
    """Kohl & Stone's finite-difference policy gradient over a box in normalized coordinates."""

    name = "pg"
    evaluates_center = True
    takes_foreign_points = True  # contiguity (PG-RC sets its threshold; PG's options have none)

    @dataclass
    class Options:
        eta: float = option(3.0, "η, the step size in units of ε (paper 3)", low=STEP_MIN, high=100)
        eps: float = option(0.1, "ε as a fraction of each parameter's range Δ (paper 0.1)", low=FRACTION_MIN, high=1)
        policies_factor: float = option(0.7, "Λ: p = max(2, round(Λ·k)) policies per iteration (paper 0.7)",
                                        low=0, high=100, low_open=True)
        average: int = option(3, "the recommendation: the mean of the last `average` centers since the session's "
                              "start or the last jump (contiguity); 1 = the center itself, as the paper returns it",
                              low=1, high=100, integer=True)
        step_rule: str = option("fixed", "the step's length η·ε: fixed (the paper) | adaptive (beyond the paper: a "
                                "multiplier m of η, halved when the step direction turns back, ×1.25 when it "
                                "agrees, within [step_min, step_max]; docs/algorithm.md, \"The step\")",
                                choices=("fixed", "adaptive"))
        step_min: float = option(0.5, "adaptive: the smallest multiplier m of η (the step m·η·ε; 0.5·3·0.1 = 0.15 "
                                 "of Δ)", low=STEP_MIN, high=1)
        step_max: float = option(2.0, "adaptive: the largest multiplier m of η (2·3·0.1 = 0.6 of Δ while "
                                 "successive steps agree); ≥ step_min", low=0, high=10, low_open=True)

        def __post_init__(self) -> None:
            check_fields(self, "algorithm")  # each field against its own bounds (option metadata)
            # across fields, in code: the largest multiplier is at least the smallest
            check(self.step_min <= self.step_max, "step_max", self.step_max,
                  f"must be in [step_min={self.step_min}, 10] (the largest multiplier of η; default 2)")

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        self.x = self.x0.copy()
        self._active = self.learn.copy()
        self.eta = float(self.options.eta)  # η
        self.policies_factor = float(self.options.policies_factor)  # Λ
        self._pending: np.ndarray | None = None  # signs of the asked policies, (p, n) in {-1, 0, 1}
        self._trail: list[np.ndarray] = [self.x.copy()]  # the last `average` centers (recommendation)
        self.step_scale = 1.0  # m: the adaptive step's multiplier of η (1 with the fixed step)
        self._last_direction: np.ndarray | None = None  # g of the last step taken (adaptive step)
        self.center_fitness = float("nan")  # the last score told of the center (kind="center", or adopted)

    # -- the protocol ----------------------------------------------------------------------

    @property
    def center(self) -> np.ndarray:
        return self.x

    def recommendation(self) -> np.ndarray:
        """The mean of the last ``average`` centers (fewer right after the start or a jump).

        PG's step has a fixed length η·ε, so once near an optimum its center jitters around it at
        about that radius; the mean of the last few centers is nearer (iterate averaging, Polyak &
        Juditsky 1992). It lags a moving center by (m − 1)/2 steps; m = 3 costs at most one step
        while the center still climbs (docs/algorithm.md, "What PG returns")."""
        return np.mean(self._trail, axis=0) if len(self._trail) > 1 else self.x.copy()

    @property
    def active(self) -> np.ndarray:
        return self._active

    @active.setter
    def active(self, mask: np.ndarray) -> None:
        self._active = np.asarray(mask, bool)

    @property
    def converged(self) -> bool:
        """True when no parameter is active any more (PG-RC froze them all)."""
        return not self._active.any()

    @property
    def stop_reason(self) -> str:
        if not self.learn.any():
            return "nothing to learn"
        return "converged: every parameter frozen" if self.converged else ""

    def num_policies(self) -> int:
        """p = max(2, round(Λ·k)), k = number of active parameters (0 when converged)."""
        k = int(self._active.sum())
        return 0 if k == 0 else max(2, int(round(self.policies_factor * k)))

    def batch_size(self) -> int:
        return self.num_policies()

    def ask(self) -> list[np.ndarray]:
        """The p policies of the next iteration: x + ρ, ρ_j ∈ {−ε_j, 0, +ε_j} on active j."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice without tell()")
        p = self.num_policies()
        signs = np.zeros((p, self.x.size), dtype=np.int8)
        idx = np.flatnonzero(self._active)
        signs[:, idx] = self.rng.integers(-1, 2, size=(p, idx.size))
        self._pending = signs
        return [np.clip(self.x + s * self.eps, 0.0, 1.0) for s in signs]

    def tell(self, points: list[np.ndarray], fitness: list[float] | np.ndarray, kind: str = BATCH) -> Step:
        """``"batch"``: the asked policies and their scores; estimate the gradient and step (Fig. 1,
        lines 9–22). ``"center"``: its center's score, kept (``center_fitness``). ``"foreign"``:
        contiguity's trials (lines 24–34): continue from the best that beats the center's score."""
        pts, f = told(points, fitness, kind, n=1 if kind == CENTER else None)
        if kind == CENTER:
            return self._tell_center(pts[0], float(f[0]))
        if kind == FOREIGN:
            return self._tell_foreign(pts, f)
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        signs, self._pending = self._pending, None
        asked = np.clip(self.x + signs * self.eps, 0.0, 1.0)
        if len(pts) != len(asked) or not all(np.allclose(x, a, rtol=0.0, atol=1e-9) for x, a in zip(pts, asked)):
            raise ValueError(f"tell() of a batch needs the {len(asked)} points ask() returned, in their order")
        self.iteration += 1
        gradient = self._gradient(signs, f)
        direction = self._step(gradient)
        self._trail = (self._trail + [self.x.copy()])[-int(self.options.average):]
        relevance, frozen = self._update_relevance(direction, signs, f)
        info = {"step_scale": self.step_scale} if self.options.step_rule == "adaptive" else {}
        return Step(gradient, direction, relevance, self._active.copy(), frozen, info=info)

    def _tell_center(self, x: np.ndarray, f: float) -> Step:
        """Its center's score (the learner evaluated it after the step): kept as ``center_fitness``,
        what foreign points must beat."""
        if not np.allclose(x, self.x, rtol=0.0, atol=1e-9):
            raise ValueError("tell(kind='center') needs the optimizer's center")
        self.center_fitness = f
        return Step()

    def _tell_foreign(self, pts: list[np.ndarray], f: np.ndarray) -> Step:
        """Points it did not ask for (contiguity, Fig. 1 lines 24–34): continue from the best (the
        first of equals) if it beats the center's score; a center never scored is beaten by none."""
        if not pts:
            return Step()
        i = int(np.argmax(f))
        if not f[i] > self.center_fitness:
            return Step()
        self._jump(pts[i])
        self.center_fitness = float(f[i])
        return Step(adopted=i)

    def _jump(self, x: np.ndarray) -> None:
        """Continue from another point (contiguity, Fig. 1 line 33); inactive parameters included."""
        self.x = np.clip(np.asarray(x, float).copy(), 0.0, 1.0)
        self._trail = [self.x.copy()]  # a jump: the centers before it are another walk

    # -- the math ------------------------------------------------------------------------

    def _gradient(self, signs: np.ndarray, f: np.ndarray) -> np.ndarray:
        """A_j = F̄+ − F̄−, or 0 if the 0-group beats both or a ±ε group is empty (lines 10–15)."""
        A = np.zeros(self.x.size)
        for j in np.flatnonzero(self._active):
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
        """g = A/|A|; u_j ← u_j + m·η·ε_j·g_j, clipped to the box (lines 21–22; m = 1 with the paper's
        fixed step, else ``_adapt``'s multiplier)."""
        norm = float(np.linalg.norm(A))
        if norm == 0.0:
            return np.zeros_like(A)
        g = A / norm
        if self.options.step_rule == "adaptive":
            self._adapt(g)
        self.x = np.clip(self.x + self.step_scale * self.eta * self.eps * g, 0.0, 1.0)
        return g

    def _adapt(self, g: np.ndarray) -> None:
        """The adaptive step (beyond the paper): m ← m/2 when g turns back on the last step taken
        (g·g_prev < 0: the last one overshot, or the center is where noise decides), m ← 1.25·m when
        they agree (> 0: still climbing), within [step_min, step_max]; then this step is m·η·ε."""
        if self._last_direction is not None:
            c = float(g @ self._last_direction)
            if c < 0:
                self.step_scale *= 0.5
            elif c > 0:
                self.step_scale *= 1.25
            o = self.options
            self.step_scale = float(min(max(self.step_scale, o.step_min), o.step_max))
        self._last_direction = g.copy()

    def _update_relevance(self, g: np.ndarray, signs: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, list[int]]:
        """Plain PG keeps every parameter; PG-RC overrides this."""
        return np.full(self.x.size, np.nan), []
