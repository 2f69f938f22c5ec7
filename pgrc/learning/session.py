"""A session: one optimizer run at one layer, its budget, and the point it returns.

The point a session returns (the strategy's result, and where the next layer starts) must not be
its luckiest evaluation: with tens of centers, each the mean of a few noisy experiments, the best
noisy one is optimistic. With ``selection.rule=race`` (the default) the session keeps part of its
budget, and at its end re-evaluates its incumbent, its optimizer's recommendation and its best
centers on the same fresh seeds (a paired comparison); a challenger replaces the incumbent only
with evidence (``pgrc.learning.race``). ``selection.rule=best`` returns the best noisy center (the paper's "best iterate").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pgrc.errors import PgrcError, PluginError, one_line
from pgrc.learning.layers import SessionPlan


@dataclass
class Request:
    """One evaluation to make: ``repeats`` experiments of ``x`` for ``session``."""

    session: Session
    x: np.ndarray
    role: str
    index: int  # the evaluation's index within its role (seeds)
    seed_iteration: int | None = None  # default: the session's iteration
    chain: tuple[str, ...] | None = None  # default: the session's prefix (a look-ahead race runs a whole chain)
    weights: dict[str, float] | None = None  # default: the session's terms (a whole chain: every term)


@dataclass
class Session:
    plan: SessionPlan
    mask: np.ndarray  # parameters it learns
    budget: int
    reserve: int  # evaluations kept for the race at the end
    optimizer: Any
    weights: dict[str, float]
    x0: np.ndarray
    used: int = 0
    iteration: int = 0
    center_fitness: float = float("nan")  # the iteration record's; the optimizer that asked for it is told it too
    start_fitness: float = float("nan")  # the start point's evaluation at iteration 0
    stop_reason: str = ""
    frozen: list[str] = field(default_factory=list)
    seen: list[tuple[float, np.ndarray]] = field(default_factory=list)  # (learning fitness, point) of centers
    result_x: np.ndarray | None = None  # the point it returns
    result_fitness: float = -math.inf  # its learning-time estimate (race mean, or the best noisy center)
    best_noisy: float = -math.inf  # the best noisy center (optimism of the paper's rule)
    race: list[dict[str, Any]] = field(default_factory=list)  # the raced candidates and their fresh means
    handover: dict[str, Any] | None = None  # selection.handover: the two starts' means and the one kept
    # evaluations no selection looked at (the start's, the hand-over's): (point, experiments' fitness);
    # where seeds cannot be replayed (a robot) the race counts them instead of repeating them
    unselected: list[tuple[np.ndarray, list[float]]] = field(default_factory=list)
    race_cost: dict[str, int] = field(default_factory=dict)  # the race's new evaluations, experiments, reused
    exact: Any = None  # pgrc.learning.exact.Exactness: what has no effect, exactly (None: the optimizer takes none)
    center_ref: tuple[np.ndarray, int, list[dict[str, Any]]] | None = None  # the center's last evaluation:
    # (point, seed iteration, experiments), what an inert probe is compared with

    @property
    def running(self) -> bool:
        return not self.stop_reason

    # -- the optimizer protocol, checked (pgrc.optimizers.protocol) ---------------------------------

    def ask(self, n: int, algorithm: str) -> list[np.ndarray]:
        """The optimizer's points, checked (``n`` finite values each) and clipped to the box."""
        pts = []
        for i, x in enumerate(self.optimizer.ask()):
            x = np.asarray(x, float)
            if x.shape != (n,) or not np.all(np.isfinite(x)):
                raise PluginError(f"algorithm '{algorithm}': ask() point {i} of session {self.plan.id} "
                                  f"has shape {x.shape} or non-finite values; need {n} finite values in [0, 1]")
            pts.append(np.clip(x, 0.0, 1.0))
        return pts

    def tell(self, algorithm: str, points: list[np.ndarray], fitness: list[float], kind: str = "batch") -> Any:
        """Tell the optimizer evaluated points and their fitness, in order (``kind``: the batch it asked
        for, its center, or foreign points); its ``Step``, checked. A fault of the optimizer stops the
        run with one line naming it."""
        from pgrc.optimizers.protocol import BATCH, FOREIGN, Step

        what = f"tell() of session {self.plan.id}" if kind == BATCH else f"tell(kind={kind!r}) of session {self.plan.id}"
        try:
            step = self.optimizer.tell(points, fitness) if kind == BATCH else self.optimizer.tell(points, fitness, kind=kind)
        except PgrcError:
            raise
        except Exception as exc:
            raise PluginError(f"algorithm '{algorithm}': {what} failed: {type(exc).__name__}: "
                              f"{one_line(exc)} (see docs/writing-optimizers.md)") from exc
        if not isinstance(step, Step):
            raise PluginError(f"algorithm '{algorithm}': {what} returned {type(step).__name__}, "
                              "not a pgrc.optimizers.Step (see docs/writing-optimizers.md)")
        i = step.adopted
        if i is not None and (kind != FOREIGN or isinstance(i, bool) or not isinstance(i, (int, np.integer))
                              or not 0 <= i < len(points)):
            raise PluginError(f"algorithm '{algorithm}': {what} returned Step.adopted={i!r}; "
                              + (f"need None or the index of a told point, 0..{len(points) - 1}" if kind == FOREIGN
                                 else "only foreign points are adopted (None otherwise)"))
        return step

    def consider(self, x: np.ndarray, fitness: float) -> None:
        """A center (or contiguity point) was evaluated: remember it as a candidate."""
        if not math.isfinite(fitness):
            return
        self.seen.append((float(fitness), np.array(x, float)))
        if fitness > self.best_noisy:
            self.best_noisy = float(fitness)
        if fitness > self.result_fitness or self.result_x is None:
            self.result_fitness, self.result_x = float(fitness), np.array(x, float)

    def top(self, n: int) -> list[tuple[float, np.ndarray]]:
        """The ``n`` best distinct points seen, best first."""
        out: list[tuple[float, np.ndarray]] = []
        for f, x in sorted(self.seen, key=lambda t: -t[0]):
            if not any(np.array_equal(x, y) for _, y in out):
                out.append((f, x))
            if len(out) == n:
                break
        return out

    def race_candidates(self, extra: int, chain_start: np.ndarray | None = None,
                        chain_incumbent: bool = True) -> list[tuple[str, np.ndarray]]:
        """The incumbent first — ``chain_start`` ⁰X when given and ``chain_incumbent``, else the
        session's start —, then the other of the two, the optimizer's recommendation and the
        ``extra`` best centers, distinct."""
        cands: list[tuple[str, np.ndarray]] = []
        chain = [("chain start", np.asarray(chain_start, float))] if chain_start is not None else []
        cands += (chain + [("start", self.x0)]) if chain_incumbent else ([("start", self.x0)] + chain)
        rec = np.asarray(self.optimizer.recommendation(), float)
        cands.append(("recommendation", rec))
        cands += [(f"center {i + 1}", x) for i, (_, x) in enumerate(self.top(extra))]
        out: list[tuple[str, np.ndarray]] = []
        for label, x in cands:
            if not any(np.allclose(x, y, atol=1e-12) for _, y in out):
                out.append((label, np.array(x, float)))
        return out
