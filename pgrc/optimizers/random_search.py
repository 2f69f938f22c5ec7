"""Uniform random search as a pgrc optimizer (``algorithm=random``): the baseline every learner
must beat, on the same ask/tell road as PG, PG-RC and CMA-ES."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pgrc.optimizers.protocol import BATCH, Optimizer, Step, told
from pgrc.options import check_fields, option
from pgrc.params import FRACTION_MIN


class RandomSearch(Optimizer):
    """Uniform random search in a box around the start (``algorithm=random``): the baseline
    every learner must beat. Its center is the best point seen (by its noisy fitness)."""

    name = "random"

    @dataclass
    class Options:
        batch: int = option(10, "points per iteration", low=1, high=10000, integer=True)
        radius: float = option(1.0, "half-width of the sampling box around the start, as a fraction of each "
                               "parameter's range Δ (1: the whole box)", low=FRACTION_MIN, high=1)
        eps: float = option(0.1, "ε as a fraction of Δ (unused; kept for the parameter space)", low=FRACTION_MIN,
                            high=1)

        def __post_init__(self) -> None:
            check_fields(self, "algorithm")  # each field against its bounds (option metadata)

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        self._best, self._best_f = self.x0.copy(), -math.inf

    def batch_size(self) -> int:
        return int(self.options.batch) if self.learn.any() else 0

    @property
    def stop_reason(self) -> str:
        return "" if self.learn.any() else "nothing to learn"

    def ask(self) -> list[np.ndarray]:
        r = float(self.options.radius)
        lo, hi = np.clip(self.x0 - r, 0, 1), np.clip(self.x0 + r, 0, 1)
        pts = np.repeat(self.x0[None, :], int(self.options.batch), axis=0)
        idx = np.flatnonzero(self.learn)
        pts[:, idx] = self.rng.uniform(lo[idx], hi[idx], size=(pts.shape[0], idx.size))
        return list(pts)

    def tell(self, points: list[np.ndarray], fitness: list[float] | np.ndarray, kind: str = BATCH) -> Step:
        """The told points and their scores: the best of them replaces the best so far if it scores
        higher. It evaluates no center and takes no foreign points."""
        pts, f = told(points, fitness, kind)
        if kind != BATCH:
            raise ValueError(f"optimizer '{self.name}' is told its batch only (evaluates_center and "
                             f"takes_foreign_points are False), not kind={kind!r}")
        if not pts:
            raise ValueError("tell() of a batch needs the points ask() returned; got none")
        i = int(np.argmax(f))
        if f[i] > self._best_f:
            self._best, self._best_f = pts[i].copy(), float(f[i])
        self.iteration += 1
        return Step(active=self.learn.copy(), info={"best_so_far": self._best_f})

    @property
    def center(self) -> np.ndarray:
        return self._best
