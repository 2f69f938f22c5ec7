"""Strategy contiguity (Cherubini et al. 2010, Fig. 1 lines 24–34).

After each iteration of a layer, every session v measures its distance to the other sessions w of
the layer over the layer's learned parameters, in normalized units: C(v, w) = 1/(1 + d). Each w
with C > T_c is contiguous: v evaluates w's learned values on top of its own inherited ones (on
its own budget, nearest first) and continues from the best of them if it beats its own center.
That last rule is the optimizer's (it ``takes_foreign_points``): the learner tells it the trial
points and their fitness, ``tell(points, fitness, kind="foreign")``, and its ``Step.adopted`` says
which it continues from (``pgrc.optimizers.protocol``).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def trials(sessions: list[Any], threshold: float) -> tuple[dict[str, list[str]], list[tuple[Any, np.ndarray, int, str]]]:
    """The contiguous sessions of each session, and the points to try: [(session, point, k, from)]."""
    layer_mask = np.any([s.mask for s in sessions], axis=0)
    centers = {s.plan.id: np.asarray(s.optimizer.center, float).copy() for s in sessions}
    clusters: dict[str, list[str]] = {}
    points: list[tuple[Any, np.ndarray, int, str]] = []
    for v in sessions:
        near = []
        for w in sessions:
            if w is v:
                continue
            d = float(np.linalg.norm(centers[v.plan.id][layer_mask] - centers[w.plan.id][layer_mask]))
            if 1.0 / (1.0 + d) > threshold:
                near.append((d, w))
        near.sort(key=lambda t: t[0])
        room = v.budget - v.reserve - v.used
        near = near[: max(room, 0)]
        clusters[v.plan.id] = [w.plan.id for _, w in near]
        for k, (_, w) in enumerate(near):
            x = centers[v.plan.id].copy()
            x[layer_mask] = centers[w.plan.id][layer_mask]  # w's learned values, v's inherited ones
            points.append((v, x, k, w.plan.id))
    return clusters, points


def by_session(points: list[tuple[Any, np.ndarray, int, str]],
               fitness: list[float]) -> list[tuple[Any, list[np.ndarray], list[float], list[str]]]:
    """``trials``' points with their fitness, per session in the order they came (nearest first):
    [(session, points, fitness, the session each point came from)]."""
    out: dict[str, tuple[Any, list[np.ndarray], list[float], list[str]]] = {}
    for (v, x, _, w), f in zip(points, fitness):
        entry = out.setdefault(v.plan.id, (v, [], [], []))
        entry[1].append(x)
        entry[2].append(f)
        entry[3].append(w)
    return list(out.values())
