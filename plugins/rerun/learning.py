"""Learning metrics to Rerun, on the ``evaluation`` timeline (paths in ``entities``).

Evaluation records give the fitness of every evaluation, the centers' learning curve and the
best center so far; iteration records give relevance (paper Fig. 6, with the threshold T_r), the
size of the active set J and the contiguity cluster P_v. An iteration record carries no
evaluation index: it is placed at the latest evaluation index seen, the one that ended it.

Scalars are buffered per entity and sent with ``send_columns`` at most every
``flush_interval`` seconds (and on ``flush()``): one call per entity instead of one per value.
The rows are the same whenever they are flushed; a live viewer lags by at most the interval.
"""

from __future__ import annotations

import math
import time
from typing import Any

from . import entities as paths

ROLE_MARKERS = {"policy": "circle", "center": "diamond", "contiguity": "cross", "final": "asterisk"}
THRESHOLD_COLOR = (220, 40, 40, 255)


class LearningLogger:
    """Keeps the books that the plots need (best so far, frozen sets, styles logged)."""

    def __init__(self, rec: Any, relevance_threshold: float | None = None, flush_interval: float = 1.0) -> None:
        self.rec = rec
        self.relevance_threshold = relevance_threshold
        self.flush_interval = flush_interval
        self._pending: dict[str, tuple[list[int], list[float]]] = {}
        self._flushed_at = time.monotonic()
        self.last_evaluation = 0
        self.best: dict[tuple[str, int], float] = {}
        self.frozen: dict[str, set[str]] = {}
        self._styled: set[str] = set()

    def evaluation(self, record: dict[str, Any], index: int) -> None:
        """Log one evaluation record at ``index`` (the record's own, or the final re-evaluations')."""
        import rerun as rr

        self.last_evaluation = max(self.last_evaluation, index)
        layer, role = int(record.get("layer", 0)), str(record.get("role", "policy"))
        session = str(record.get("session", ""))
        strategies = [str(s) for s in record.get("strategies") or [session]]
        self.rec.set_time(paths.EVALUATION, sequence=index)
        fitness = record.get("fitness")
        if record.get("status", "ok") != "ok":
            self.rec.log(paths.LOG, rr.TextLog(
                f"evaluation {index} ({session}, {role}) failed: {record.get('error', '')}",
                level=rr.TextLogLevel.WARN))
        if fitness is None or not math.isfinite(float(fitness)):
            return
        fitness = float(fitness)
        marker = ROLE_MARKERS.get(role, "circle")
        for strategy in strategies:
            entity = paths.fitness(strategy, layer, role)
            if entity not in self._styled:
                self._style(entity, rr.SeriesPoints(markers=marker, marker_sizes=2.0,
                                                    names=f"{strategy} L{layer} {role}"))
            self._scalar(entity, index, fitness)
            if role != "center":
                continue
            center, best = paths.center(strategy, layer), paths.best(strategy, layer)
            if center not in self._styled:
                self._style(center, rr.SeriesLines(names=f"{strategy} L{layer}"))
                self._style(best, rr.SeriesLines(names=f"best {strategy} L{layer}"))
            self._scalar(center, index, fitness)
            key = (strategy, layer)
            self.best[key] = max(self.best.get(key, -math.inf), fitness)
            self._scalar(best, index, self.best[key])

    def iteration(self, record: dict[str, Any]) -> None:
        import rerun as rr

        session = str(record.get("session", ""))
        at = self.last_evaluation
        self.rec.set_time(paths.EVALUATION, sequence=at)
        for param, value in (record.get("relevance") or {}).items():
            if value is None or not math.isfinite(float(value)):
                continue
            entity = paths.relevance(session, param)
            if entity not in self._styled:
                self._style(entity, rr.SeriesLines(names=f"{session} {param}"))
            self._scalar(entity, at, float(value))
        if record.get("relevance") and self.relevance_threshold is not None:
            entity = paths.relevance_threshold(session)
            self._style(entity, rr.SeriesLines(colors=[THRESHOLD_COLOR], widths=2.0,
                                               names=f"{session} T_r"))
            self._scalar(entity, at, float(self.relevance_threshold))
        if record.get("active") is not None:
            self._style(paths.active(session), rr.SeriesLines(names=f"{session} |J|"))
            self._scalar(paths.active(session), at, len(record["active"]))
        cluster = record.get("cluster")
        if cluster is not None:
            self._style(paths.cluster(session), rr.SeriesLines(names=f"{session} contiguous"))
            self._scalar(paths.cluster(session), at, len(cluster))
        if cluster:
            self.rec.log(paths.LOG, rr.TextLog(
                f"{session} iteration {record.get('iteration')}: contiguous with "
                + ", ".join(str(c) for c in cluster)))
        frozen = [str(f) for f in record.get("frozen") or []]
        known = self.frozen.setdefault(session, set())
        newly = [f for f in frozen if f not in known]
        if newly:
            known.update(newly)
            self.rec.log(paths.LOG, rr.TextLog(f"{session} froze " + ", ".join(newly)))

    def message(self, text: str) -> None:
        import rerun as rr

        self.rec.set_time(paths.EVALUATION, sequence=self.last_evaluation)
        self.rec.log(paths.LOG, rr.TextLog(text))

    def flush(self) -> None:
        """Send every buffered scalar, one ``send_columns`` call per entity."""
        import numpy as np
        import rerun as rr

        for entity, (indices, values) in self._pending.items():
            self.rec.send_columns(
                entity,
                indexes=[rr.TimeColumn(paths.EVALUATION, sequence=np.asarray(indices, dtype=np.int64))],
                columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
            )
        self._pending.clear()
        self._flushed_at = time.monotonic()

    def _scalar(self, entity: str, index: int, value: float) -> None:
        indices, values = self._pending.setdefault(entity, ([], []))
        indices.append(index)
        values.append(value)
        if time.monotonic() - self._flushed_at >= self.flush_interval:
            self.flush()

    def _style(self, entity: str, style: Any) -> None:
        """A series' name, colour and marker, logged once, static (callers skip building ``style``
        for an entity already styled)."""
        if entity not in self._styled:
            self._styled.add(entity)
            self.rec.log(entity, style, static=True)
