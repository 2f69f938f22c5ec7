"""CMA-ES (pycma) as a pgrc optimizer: the same ask/tell road as PG and PG-RC (random search: random_search.py).

CMA-ES (Hansen's covariance matrix adaptation evolution strategy) samples ``popsize`` points from
a Gaussian around its mean, ranks them, and adapts the mean, the step size σ and the covariance.
It runs in the normalized box [0, 1]^k of the session's learned parameters (pycma's bound
handling); the other parameters stay at the session's start. Its samples are drawn from the
session's own generator, so a run is deterministic for its seed and can be saved and restored.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from pgrc.optimizers.protocol import BATCH, CENTER, FOREIGN, Optimizer, Step, told
from pgrc.options import check_fields, option
from pgrc.params import FRACTION_MIN


class _Randn:
    """pycma's ``randn`` option, drawing from the session's generator (picklable, unlike a lambda)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class CMAES(Optimizer):
    """CMA-ES over the session's learned parameters (``algorithm=cmaes``)."""

    name = "cmaes"
    takes_foreign_points = False  # contiguity: CMA-ES keeps its own mean

    @dataclass
    class Options:
        sigma0: float = option(0.1, "initial step size σ0, as a fraction of each parameter's range Δ",
                               low=FRACTION_MIN, high=1)
        popsize: Optional[int] = option(None, "λ, points per generation", low=2, high=10000, integer=True,
                                        none="pycma's 4 + ⌊3 ln k⌋")
        evaluate_mean: bool = option(True, "evaluate (and count) the mean after each generation: the learning curve")
        eps: float = option(0.1, "ε as a fraction of Δ (unused by CMA-ES; kept for the parameter space's ε column)",
                            low=FRACTION_MIN, high=1)
        tolfun: float = option(1e-11, "pycma's stop when the fitness range of recent generations falls below this "
                               "(at most 1: the terms score in [0, 1], a larger one stops at the first generation)",
                               low=0, high=1)

        def __post_init__(self) -> None:
            check_fields(self, "algorithm")  # each field against its bounds (option metadata)

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        import cma

        self.evaluates_center = bool(self.options.evaluate_mean)
        self._idx = np.flatnonzero(self.learn)
        self._pending: list[np.ndarray] | None = None
        self.mean_fitness = float("nan")  # the last score told of the mean (kind="center", evaluate_mean)
        self.es = None
        if self._idx.size:
            opts = {
                "bounds": [0.0, 1.0],
                "randn": _Randn(rng),
                "verbose": -9,
                "verb_log": 0,
                "verb_disp": 0,
                "tolfun": float(self.options.tolfun),
                "seed": 1,  # unused: samples come from ``randn``; set so pycma does not seed numpy itself
            }
            if self.options.popsize is not None:
                opts["popsize"] = int(self.options.popsize)
            if self._idx.size == 1:  # pycma needs ≥ 2 dimensions: learn a second, dummy coordinate
                self._dummy = True
                start = [float(self.x0[self._idx[0]]), 0.5]
            else:
                self._dummy = False
                start = [float(v) for v in self.x0[self._idx]]
            self.es = cma.CMAEvolutionStrategy(start, float(self.options.sigma0), opts)

    def _embed(self, z: np.ndarray) -> np.ndarray:
        x = self.x0.copy()
        x[self._idx] = np.clip(np.asarray(z, float)[: self._idx.size], 0.0, 1.0)
        return x

    def batch_size(self) -> int:
        return 0 if self.es is None or self.stop_reason else int(self.es.popsize)

    def ask(self) -> list[np.ndarray]:
        if self._pending is not None:
            raise RuntimeError("ask() called twice without tell()")
        self._pending = [np.asarray(z, float) for z in self.es.ask()]
        return [self._embed(z) for z in self._pending]

    def tell(self, points: list[np.ndarray], fitness: list[float] | np.ndarray, kind: str = BATCH) -> Step:
        """``"batch"``: pycma's ``tell`` of the told points (their learned coordinates; pycma knows
        the ones it sampled, and takes others as new solutions) and their scores. ``"center"``: the
        mean's score (``evaluate_mean``), kept as ``mean_fitness``. It takes no foreign points."""
        pts, f = told(points, fitness, kind, n=1 if kind == CENTER else None)
        if kind == CENTER:
            self.mean_fitness = float(f[0])
            return Step()
        if kind == FOREIGN:
            raise ValueError(f"optimizer '{self.name}' takes no foreign points (takes_foreign_points is False)")
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        if len(pts) != len(self._pending):
            raise ValueError(f"tell() of a batch needs the {len(self._pending)} points ask() returned; got {len(pts)}")
        asked, self._pending = self._pending, None
        z = []
        for x, a in zip(pts, asked):
            k = self._idx.size
            if np.array_equal(x[self._idx], np.clip(a[:k], 0.0, 1.0)):
                z.append(a)  # the sample as asked (the learner's clipping undone: pycma knows it by its bytes)
            else:  # another point: its learned values (a dummy coordinate, k = 1, as sampled)
                v = a.copy()
                v[:k] = x[self._idx]
                z.append(v)
        self.es.tell(z, list(-f))  # pycma minimizes
        self.iteration += 1
        return Step(active=self.learn.copy(), info={"sigma": float(self.es.sigma), "best_in_batch": float(f.max())})

    @property
    def center(self) -> np.ndarray:
        return self.x0 if self.es is None else self._embed(self.es.mean)

    @property
    def stop_reason(self) -> str:
        if self.es is None:
            return "nothing to learn"
        stop = {k: v for k, v in self.es.stop().items() if k not in ("maxiter", "maxfevals")}
        return ("cma: " + ", ".join(f"{k}" for k in stop)) if stop else ""
