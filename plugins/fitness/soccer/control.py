"""f_BC, the ball-control term of the soccer world (paper eq. 2): ball kept, heading at release.

No mujoco import: the term reads the trace's control phase, ``phase.data`` as filled by the
scenario (``heading_error_to_goal``) and by the control behaviors (``chin_gap_mean``,
``ball_lost``; ``pgrc_plugins.soccer.ballcontrol.PossessionMonitor``).
"""

from __future__ import annotations

import math

from pgrc.options import measurement
from pgrc.world import FitnessTerm, Trace

from .approach import FIELD_SPAN, HEADING

KEEP_WEIGHT = 0.6
HEADING_WEIGHT = 0.4
GAP_SCALE = 0.08  # m: mean chin gap at which the keep part reaches 0
LOST_FACTOR = 0.5  # keep part multiplied by this if the ball got away during the phase
TIMEOUT_FACTOR = 0.5  # whole term multiplied by this if the control timed out


class ControlTerm(FitnessTerm):
    """f_BC ∈ [0, 1] of the control phase.

    With ḡ the mean chin gap (m) over the phase's ticks (|chin tip − ball center| − r, floored at
    0), L = 1 if the gap ever exceeded 10 cm (ball lost), ψ the heading error toward the goal
    (ball → goal direction minus heading) when the phase ends:

        keep    k = max(0, 1 − ḡ/0.08) · (0.5 if L else 1)
        heading h = (1 + cos ψ)/2
        f_BC    = c · (0.6·k + 0.4·h),   c = 1 if the control was done, 0.5 if it timed out,

    and f_BC = 0 if the control did not run, fell, or the experiment failed.
    """

    name = "control"
    world = "soccer"
    role = "control"
    doc = "f_BC: ball kept near the chin during the phase, heading toward the goal at release"
    measurements = {
        "chin_gap_mean": measurement("m", "mean gap between the chin tip and the ball over the phase", low=0,
                                     high=FIELD_SPAN),
        "ball_lost": measurement("", "the gap ever exceeded 10 cm during the phase", boolean=True),
        "heading_error_to_goal": HEADING,
    }

    def score(self, trace: Trace) -> float:
        phase = trace.finished("control")
        if phase is None:
            return 0.0
        d = phase.data
        keep = max(0.0, 1.0 - d["chin_gap_mean"] / GAP_SCALE) * (LOST_FACTOR if d["ball_lost"] else 1.0)
        heading = 0.5 * (1.0 + math.cos(d["heading_error_to_goal"]))
        value = (1.0 if phase.outcome == "done" else TIMEOUT_FACTOR) * (KEEP_WEIGHT * keep + HEADING_WEIGHT * heading)
        return min(1.0, max(0.0, value)) if math.isfinite(value) else 0.0

