"""Recorded rollouts (``pgrc.world.Frames``) to Rerun, one whole rollout per ``send_columns`` call.

Each rollout lives under its own subtree ``world/rollouts/<evaluation>/<repeat>`` (paths in
``entities``), so rollouts never overwrite one another:

* on ``sim_time`` every recorded rollout plays from t = 0 (hide the ones you don't want in the
  viewer's blueprint panel, or open one subtree as the 3D view's origin);
* on ``evaluation`` the 3D view shows the rollouts of the latest recorded evaluation at or before
  the cursor, in their final pose with the ball's whole path: the previous evaluation's subtree is
  cleared (on the ``evaluation`` timeline only) when the next one is logged. Scrubbing
  ``evaluation`` thus steps from rollout to rollout.

A rollout's geometry is logged once, at (``evaluation`` = its index, ``sim_time`` = its first
frame); its poses go to ``sim_time`` in one ``send_columns`` call per body, and its final pose
once more to ``evaluation``.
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
    indexes = [rr.TimeColumn(paths.SIM_TIME, duration=t)]
    moving = []
    for b, body in enumerate(frames.body_names):
        kind = world.kind(body) if world is not None else "robot"
        if kind == "field" or body == "world":
            continue  # welded to the world: drawn once, statically, under world/field
        moving.append((b, paths.rollout_body(evaluation, repeat, body, kind or "robot"), body))
    rec.set_time(paths.EVALUATION, sequence=evaluation)
    rec.set_time(paths.SIM_TIME, duration=float(t[0]))
    for b, entity, body in moving:  # the geometry, on both timelines, at the first frame
        log_body_shapes(rec, entity, world.bodies.get(body) if world is not None else None)
    translation = np.asarray(frames.xpos, dtype=np.float32)
    quaternion = wxyz_to_xyzw(frames.xquat).astype(np.float32)
    for b, entity, _ in moving:  # the whole rollout on sim_time, one call per body
        rec.send_columns(entity, indexes=indexes, columns=rr.Transform3D.columns(
            translation=translation[:, b], quaternion=quaternion[:, b]))
    rec.reset_time()
    rec.set_time(paths.EVALUATION, sequence=evaluation)
    for b, entity, _ in moving:  # the final pose, on the evaluation timeline only
        rec.log(entity, rr.Transform3D(translation=translation[-1, b], quaternion=quaternion[-1, b]))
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
