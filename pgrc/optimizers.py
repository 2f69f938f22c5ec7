"""The optimizer protocol (ask/tell) and the policy-gradient optimizer PG (Kohl & Stone 2004); PG-RC,
PG with parameter relevance, builds on it in pgrc/pg_rc.py.

Every optimizer works in normalized coordinates u ∈ [0, 1]^n (``pgrc.params.ParameterSpace``) and
knows nothing of strategies, budgets or layers. The learner talks to it only through
:class:`Optimizer`: it asks for a batch of points, has them evaluated, tells the scores, and reads
the optimizer's ``center`` (where it stands), ``recommendation()`` (what it would return now) and
``stop_reason``. How an optimizer plugs in is in docs/writing-optimizers.md.

Symbols (Cherubini et al. 2010, §4):
    ε_j   perturbation of parameter j (``eps``, normalized: paper ε_j = 0.1·Δ_j → 0.1)
    η     step size, in units of ε (paper η = 3): u_j ← u_j + η·ε_j·g_j
    Λ     policies per active parameter: p = max(2, round(Λ·k)) (paper Λ = 0.7)
    T_r   relevance threshold (paper 0.03)
    λ     forgetting factor of the relevance average (paper 0.8)
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Optional

import numpy as np

from .errors import ConfigError
from .options import check_fields, option


@dataclass
class Step:
    """What one ``tell`` did, for the journal's ``iterations.jsonl``. Every field is optional:
    an optimizer fills what it has (``None`` = not applicable)."""

    gradient: Optional[np.ndarray] = None  # PG: A_j (raw finite differences, 0 for inactive j)
    direction: Optional[np.ndarray] = None  # PG: g = A/|A| (unit vector, or zeros)
    relevance: Optional[np.ndarray] = None  # PG-RC: R_j (nan where never active)
    active: Optional[np.ndarray] = None  # bool mask of the parameters still learned after this step
    newly_frozen: list[int] = field(default_factory=list)  # indices that left the active set now
    info: dict[str, float] = field(default_factory=dict)  # anything else worth a column (e.g. CMA-ES σ)


def check(cond: bool, key: str, value: Any, valid: str) -> None:
    """Raise the one-line ``ConfigError`` of an optimizer option: ``algorithm.<key>=<value> is invalid``."""
    if not cond:
        raise ConfigError(f"algorithm.{key}={value!r} is invalid; {valid}")


def finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


class Optimizer(abc.ABC):
    """The ask/tell protocol between the learner and an optimizer.

    The learner builds one optimizer per session: ``Cls(x0, eps, learn, rng, options)`` with

    :param x0: start point, normalized, shape (n,).
    :param eps: per-parameter perturbation ε_j, normalized (the parameters' own ε or
        ``algorithm.eps``·Δ); optimizers may use it as a scale.
    :param learn: bool mask of the parameters this session learns; the others must stay at x0.
    :param rng: the only source of randomness (seeded per run, layer and session).
    :param options: an instance of ``Cls.Options`` (a dataclass: the ``algorithm.*`` keys).

    Each iteration the learner calls ``ask()`` once, evaluates every point (each counts one
    evaluation against the session's budget), calls ``tell(fitness)`` once with the scores in the
    same order (higher is better), then, if ``evaluates_center``, evaluates ``center`` once more
    (counted too) for the learning curve. Before asking it checks ``stop_reason`` and that
    ``batch_size() + evaluates_center`` evaluations fit in the budget left.
    """

    #: the ``algorithm.name`` it is registered under (set by the class)
    name: ClassVar[str] = ""

    @dataclass
    class Options:
        """The optimizer's ``algorithm.*`` keys, with their defaults (none here)."""

    #: True: the learner evaluates (and counts) ``center`` after every ``tell`` (PG, Fig. 1 line 23).
    #: False: nothing more is evaluated, and the iteration's ``center_fitness`` (the learning curve,
    #: pgrc-compare's "to target") is the best fitness among the points it asked for.
    evaluates_center: ClassVar[bool] = False
    #: True: ``set_center`` works, so the learner may run contiguity trials (PG-RC, Fig. 1 lines 24–34).
    accepts_center: ClassVar[bool] = False
    #: the T_c of contiguity for this optimizer (None: no contiguity); PG-RC reads it from its options
    contiguity_threshold: Optional[float] = None
    #: what the learner may tell it of parameters with no effect (``exclude``/``include``):
    #: "unread" (no experiment of the session read them), "inert" (under common random numbers, a
    #: perturbation changed no paired experiment), "transfer" (the frozen set of ``start.from=RUN_DIR``).
    #: Empty: nothing (PG, CMA-ES); PG-RC with pgrc's rule: its options' choice.
    exact_relevance: frozenset[str] = frozenset()

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        if options is None:  # keywords: the Python API's shorthand for the options
            from .options import build

            options = build("algorithm", type(self).Options, kwargs)
        elif kwargs:
            raise TypeError("give the options either as an Options instance or as keywords, not both")
        self.options = options
        self.x0 = np.clip(np.asarray(x0, float).copy(), 0.0, 1.0)
        self.eps = np.asarray(eps, float)
        self.learn = np.asarray(learn, bool).copy()
        self.rng = rng
        self.iteration = 0

    # -- what every optimizer implements -----------------------------------------------------

    @abc.abstractmethod
    def batch_size(self) -> int:
        """How many points the next ``ask()`` returns (0 when there is nothing left to ask)."""

    @abc.abstractmethod
    def ask(self) -> list[np.ndarray]:
        """The next batch of points to evaluate, normalized, each of shape (n,), inside [0, 1]."""

    @abc.abstractmethod
    def tell(self, fitness: list[float] | np.ndarray) -> Step:
        """The scores of the asked points, in order (finite; failures arrive as the penalty)."""

    @property
    @abc.abstractmethod
    def center(self) -> np.ndarray:
        """Where the optimizer stands now (PG: its current point; CMA-ES: its mean)."""

    # -- what has a sensible default ---------------------------------------------------------

    def recommendation(self) -> np.ndarray:
        """The point the optimizer would return now (default: ``center``)."""
        return self.center

    @property
    def active(self) -> np.ndarray:
        """Bool mask of the parameters still being learned (default: the session's mask)."""
        return self.learn

    @property
    def stop_reason(self) -> str:
        """Why the optimizer has nothing more to do ("" while it runs)."""
        return ""

    def set_center(self, x: np.ndarray) -> None:
        """Continue from ``x`` (contiguity); only called when ``accepts_center`` is True."""
        raise NotImplementedError(f"optimizer '{self.name}' cannot move its center")

    def exclude(self, indices: list[int]) -> None:
        """Stop learning these parameters: the learner knows they have no effect (``exact_relevance``)."""
        raise NotImplementedError(f"optimizer '{self.name}' takes no exact relevance")

    def include(self, indices: list[int]) -> None:
        """Learn these excluded parameters again (read after all, or come into effect)."""
        raise NotImplementedError(f"optimizer '{self.name}' takes no exact relevance")

    def state(self) -> dict[str, Any]:
        """A snapshot to continue from later, for the user's own tools: pgrc never calls it (resume
        rebuilds the optimizer and replays the journal). The instance's attributes, generator
        included, pickled now, so later in-place changes do not leak into it."""
        import pickle

        return {"pickle": pickle.dumps(self.__dict__)}

    def restore(self, state: dict[str, Any]) -> None:
        """Go back to a ``state()``: the optimizer then asks exactly what it asked after it."""
        import pickle

        self.__dict__.update(pickle.loads(state["pickle"]))


class PG(Optimizer):
    """Kohl & Stone's finite-difference policy gradient over a box in normalized coordinates."""

    name = "pg"
    evaluates_center = True
    accepts_center = True

    @dataclass
    class Options:
        eta: float = option(3.0, "η, the step size in units of ε (paper 3)", low=0, high=100, low_open=True)
        eps: float = option(0.1, "ε as a fraction of each parameter's range Δ (paper 0.1)", low=0, high=1,
                            low_open=True)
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
                                 "of Δ)", low=0, high=1, low_open=True)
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
        self._trail = (self._trail + [self.x.copy()])[-int(self.options.average):]
        relevance, frozen = self._update_relevance(direction, signs, f)
        info = {"step_scale": self.step_scale} if self.options.step_rule == "adaptive" else {}
        return Step(gradient, direction, relevance, self._active.copy(), frozen, info=info)

    def set_center(self, x: np.ndarray) -> None:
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
