"""Nevergrad's optimizers as a pgrc optimizer (``algorithm=nevergrad algorithm.optimizer=NGOpt``).

Any optimizer of Nevergrad's registry (``nevergrad.optimizers.registry``: NGOpt, its wizard;
TBPSA and NoisyOnePlusOne for noisy problems; CMA, DE, PSO, ...) runs through Nevergrad's own
ask/tell over the session's learned parameters, an ``ng.p.Array`` bounded to the normalized box
[0, 1]^k that starts at the session's start; the other parameters stay at the start. Nothing of the
search is pgrc's: each point is Nevergrad's ``ask()``, each score goes back through its ``tell``
(Nevergrad minimizes: it is told −fitness), and the session's recommendation is Nevergrad's
``recommend()``.

Nevergrad draws from the parametrization's ``random_state``, which is seeded from the session's
generator: a run is a pure function of its seed (any evaluator, any number of workers), and
``pgrc-resume`` replays it exactly. Nevergrad plans for a budget (NGOpt chooses its algorithm by
budget, dimension and batch size): the learner gives it the evaluations it plans for the session
(``Optimizer.budget``), ``algorithm.budget`` overrides that. Install: ``pip install -e ".[nevergrad]"``.
"""

from __future__ import annotations

import difflib
import warnings
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from pgrc.errors import ConfigError
from pgrc.optimizers.library import LibraryOptimizer
from pgrc.optimizers.protocol import Step, require
from pgrc.options import check_fields, option
from pgrc.params import FRACTION_MIN

#: the names the error for an unknown optimizer suggests first (the rest of the registry is valid too)
COMMON = ("NGOpt", "TBPSA", "NoisyOnePlusOne", "OptimisticNoisyOnePlusOne", "CMA", "DiagonalCMA", "OnePlusOne",
          "DE", "TwoPointsDE", "PSO", "RandomSearch")


def registry() -> dict[str, Any]:
    """Nevergrad's optimizer registry (name → optimizer class or configured optimizer)."""
    ng = require("nevergrad", "nevergrad", "algorithm=nevergrad")
    return ng.optimizers.registry


class Nevergrad(LibraryOptimizer):
    """An optimizer of Nevergrad's registry (``algorithm.optimizer``: NGOpt, TBPSA, CMA, DE, ...)
    over the session's learned parameters, through Nevergrad's own ask/tell."""

    name = "nevergrad"

    @dataclass
    class Options:
        optimizer: str = option("NGOpt", "the optimizer's name in Nevergrad's registry (NGOpt: its wizard; TBPSA, "
                                "NoisyOnePlusOne: for noisy problems; CMA, DE, PSO, ...)", text=True,
                                valid="must be a name of Nevergrad's registry (NGOpt, TBPSA, CMA, DE, ...)")
        batch: int = option(1, "points per ask/tell round (Nevergrad's num_workers): what the evaluator may run at "
                            "once", low=1, high=10000, integer=True)
        noisy: bool = option(True, "tell Nevergrad the fitness is noisy (parametrization.function.deterministic "
                             "false): NGOpt then picks noise-aware optimizers")
        sigma: Optional[float] = option(None, "the parametrization's initial step, as a fraction of each parameter's "
                                        "range Δ", low=FRACTION_MIN, high=1,
                                        none="Nevergrad's default for a bounded array, 1/6")
        budget: Optional[int] = option(None, "the evaluations Nevergrad plans for", low=1, high=10**9, integer=True,
                                       none="what the learner plans for the session: its budget less the start's "
                                            "evaluation and the race's share")
        eps: float = option(0.1, "ε as a fraction of Δ (unused by the library; kept for the parameter space's ε "
                            "column, so that a preset's algorithm.eps applies to it too)", low=FRACTION_MIN, high=1)

        def __post_init__(self) -> None:
            check_fields(self, "algorithm")  # each field against its bounds (option metadata)
            known = registry()
            if self.optimizer not in known:
                close = difflib.get_close_matches(self.optimizer, list(known), n=4, cutoff=0.6)
                hint = f"did you mean {', '.join(close)}? " if close else ""
                raise ConfigError(
                    f"algorithm.optimizer={self.optimizer!r} is not an optimizer of Nevergrad's registry; {hint}valid: "
                    f"any of its {len(known)} names, e.g. {', '.join(c for c in COMMON if c in known)} (all: python "
                    "-c \"import nevergrad as ng; print(sorted(ng.optimizers.registry))\")")

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        self._seed = int(rng.integers(2**32 - 1))  # Nevergrad's random_state, from the session's generator
        self._ng: Any = None  # built at the first ask(), when the learner has set the budget

    def _optimizer(self) -> Any:
        if self._ng is None:
            import nevergrad as ng

            o = self.options
            p = ng.p.Array(init=self.x0[self._idx], lower=0.0, upper=1.0)
            if o.sigma is not None:
                p.set_mutation(sigma=float(o.sigma))
            p.function.deterministic = not o.noisy
            p.random_state = np.random.RandomState(self._seed)
            budget = o.budget if o.budget is not None else self.budget
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._ng = registry()[o.optimizer](parametrization=p, budget=budget, num_workers=int(o.batch))
        return self._ng

    def _ask_one(self) -> Any:
        return self._optimizer().ask()

    def _value(self, candidate: Any) -> np.ndarray:
        return np.asarray(candidate.value, float)

    def _tell(self, candidates: list[Any], points: list[np.ndarray], fitness: np.ndarray) -> Step:
        """Each score told to Nevergrad as a loss (−fitness); a point that comes back changed (the
        learner's clipping) is told as a new candidate."""
        opt = self._ng
        for x, c, v in zip(points, candidates, fitness):
            z = x[self._idx]
            if not np.array_equal(z, np.clip(c.value, 0.0, 1.0)):
                c = opt.parametrization.spawn_child(new_value=z)
            opt.tell(c, -float(v))
        return Step(active=self.learn.copy(), info={"best_in_batch": float(fitness.max())})

    def recommendation(self) -> np.ndarray:
        """Nevergrad's ``recommend()`` (the session's start before anything was told)."""
        if self._ng is None or self._ng.num_tell == 0:
            return self.x0.copy()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return self._embed(self._ng.recommend().value)
