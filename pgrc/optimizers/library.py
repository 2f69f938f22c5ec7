"""What pgrc's optimizers that run a library's own ask/tell share (Nevergrad's: nevergrad.py; Optuna's:
optuna.py): the library searches the session's learned parameters only, ``options.batch`` points a
round, and every point it asks comes back once, told with its score, before it asks again."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from pgrc.optimizers.protocol import BATCH, Optimizer, Step, told


class LibraryOptimizer(Optimizer):
    """A library's ask/tell over the session's learned parameters (the others stay at the start).

    A subclass implements ``_ask_one()`` (one of the library's handles: a candidate, a trial),
    ``_value(handle)`` (its learned coordinates, in [0, 1]) and ``_tell(handles, points, fitness)``
    (the library told each handle's score; ``points`` as the learner evaluated them); the library's
    warnings are silenced around each call. It evaluates no center and takes no foreign points."""

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        self._idx = np.flatnonzero(self.learn)
        self._pending: list[Any] | None = None

    def _ask_one(self) -> Any:
        raise NotImplementedError

    def _value(self, handle: Any) -> np.ndarray:
        raise NotImplementedError

    def _tell(self, handles: list[Any], points: list[np.ndarray], fitness: np.ndarray) -> Step:
        raise NotImplementedError

    def _embed(self, z: np.ndarray) -> np.ndarray:
        x = self.x0.copy()
        x[self._idx] = np.clip(np.asarray(z, float), 0.0, 1.0)
        return x

    def batch_size(self) -> int:
        return int(self.options.batch) if self._idx.size else 0

    @property
    def stop_reason(self) -> str:
        return "" if self._idx.size else "nothing to learn"

    def ask(self) -> list[np.ndarray]:
        if self._pending is not None:
            raise RuntimeError("ask() called twice without tell()")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._pending = [self._ask_one() for _ in range(self.batch_size())]
            return [self._embed(self._value(h)) for h in self._pending]

    def tell(self, points: list[np.ndarray], fitness: list[float] | np.ndarray, kind: str = BATCH) -> Step:
        """The batch ``ask()`` returned and its scores, told to the library (``_tell``)."""
        pts, f = told(points, fitness, kind)
        if kind != BATCH:
            raise ValueError(f"optimizer '{self.name}' is told its batch only (evaluates_center and "
                             f"takes_foreign_points are False), not kind={kind!r}")
        if self._pending is None:
            raise RuntimeError("tell() without ask()")
        if len(pts) != len(self._pending):
            raise ValueError(f"tell() of a batch needs the {len(self._pending)} points ask() returned; got {len(pts)}")
        handles, self._pending = self._pending, None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            step = self._tell(handles, pts, f)
        self.iteration += 1
        return step

    @property
    def center(self) -> np.ndarray:
        return self.recommendation()
