"""Recorded rollouts (``pgrc.world.Frames``) to Rerun, one whole rollout per ``send_columns`` call.

Each rollout lives under its own subtree ``world/rollouts/<evaluation>/<repeat>`` (paths in
``entities``), so rollouts never overwrite one another:

* on ``sim_time`` every recorded rollout plays from t = 0 (hide the ones you don't want in the
  viewer's blueprint panel, or open one subtree as the 3D view's origin);
* on ``evaluation`` the 3D view shows the rollouts of the latest recorded evaluation at or before
  the cursor, in their final pose with the ball's whole path: the previous evaluation's subtree is
  cleared (on the ``evaluation`` timeline only) when the next one is logged. Scrubbing
  ``evaluation`` thus steps from rollout to rollout.

A rollout's rows carry both timelines (``evaluation`` constant, ``sim_time`` per frame); its
geometry is logged once per rollout, at its first frame.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from . import entities as paths
from .mjcf_logger import WorldModel, log_body_shapes, wxyz_to_xyzw

BALL_TRAIL_COLOR = (255, 140, 0, 255)
BALL_TRAIL_RADIUS = 0.004


def log_rollout(
    rec: Any, world: WorldModel | None, frames: Any, evaluation: int, repeat: int, phases: Sequence[Any] = ()
) -> None:
    """Log one rollout: every moving body's pose over ``sim_time``, the ball and its path, and
    a line per behavior phase (``pgrc.world.Phase``) at the time it started."""
    import rerun as rr

    if len(frames.time) == 0:
        return
    base = paths.rollout(evaluation, repeat)
    for phase in phases:
        rec.set_time(paths.EVALUATION, sequence=evaluation)
        rec.set_time(paths.SIM_TIME, duration=float(phase.start_time))
        rec.log(f"{base}/phases", rr.TextLog(
            f"{phase.behavior} ({phase.role}) {phase.start_time:.2f}-{phase.end_time:.2f} s: {phase.outcome}"))
    t = np.asarray(frames.time, dtype=np.float64)
    n = len(t)
    indexes = [
        rr.TimeColumn(paths.EVALUATION, sequence=np.full(n, evaluation, dtype=np.int64)),
        rr.TimeColumn(paths.SIM_TIME, duration=t),
    ]
    rec.set_time(paths.EVALUATION, sequence=evaluation)
    rec.set_time(paths.SIM_TIME, duration=float(t[0]))
    for b, body in enumerate(frames.body_names):
        kind = world.kind(body) if world is not None else "robot"
        if kind == "field" or body == "world":
            continue  # welded to the world: drawn once, statically, under world/field
        entity = paths.rollout_body(evaluation, repeat, body, kind or "robot")
        log_body_shapes(rec, entity, world.bodies.get(body) if world is not None else None)
        rec.send_columns(
            entity,
            indexes=indexes,
            columns=rr.Transform3D.columns(
                translation=np.asarray(frames.xpos[:, b], dtype=np.float32),
                quaternion=wxyz_to_xyzw(frames.xquat[:, b]).astype(np.float32),
            ),
        )
    ball = frames.extra.get("ball")
    if ball is not None and len(ball):
        rec.log(
            paths.ball_trail(evaluation, repeat),
            rr.LineStrips3D([np.asarray(ball, dtype=np.float32)], radii=BALL_TRAIL_RADIUS,
                            colors=[BALL_TRAIL_COLOR]),
        )
    rec.reset_time()


def clear_rollouts(rec: Any, evaluation: int, at: int) -> None:
    """Hide evaluation ``evaluation``'s rollouts from evaluation ``at`` on (``evaluation`` timeline only)."""
    import rerun as rr

    rec.reset_time()
    rec.set_time(paths.EVALUATION, sequence=at)
    rec.log(paths.rollout_evaluation(evaluation), rr.Clear(recursive=True))
    rec.reset_time()
