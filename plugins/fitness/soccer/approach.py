"""f_WG, the approach term of the soccer world (paper eq. 2): speed, precision, stability.

No mujoco import: the term reads only the trace's approach phase (``phase.data`` as filled by
``pgrc_plugins.soccer.scenario.phase_measurements``).
"""

from __future__ import annotations

import math

from pgrc.options import measurement
from pgrc.world import FitnessTerm, Trace

SPEED_WEIGHT = 0.4
PRECISION_WEIGHT = 0.35
STABILITY_WEIGHT = 0.25
READY_SIGMA = 0.05  # m: ready-point error at which precision's distance factor is e^-1
SWAY_SIGMA = 0.08  # rad: trunk sway at which stability is e^-1
#: m: the longest distance on the field (540 × 360 cm, diagonal 6.5 m), rounded up: a distance
#: measured on it is at most this
FIELD_SPAN = 10.0
#: the measurements f_WG reads, as a robot's supervisor gives them (a simulated phase fills them itself)
HEADING = measurement("rad", "the ball→goal direction minus the robot's heading at the end, wrapped",
                      low=-math.pi, high=math.pi)


class ApproachTerm(FitnessTerm):
    """f_WG ∈ [0, 1] of the approach phase.

    With t the phase duration, T its behavior's timeout, e the distance (m) of the ball from the
    ready point at the end, ψ the angle between the robot heading and the ball→goal direction,
    σ_r, σ_p the standard deviations (rad) of trunk roll and pitch during the phase:

        speed     s = 1 − t/T if the ball was reached ("done"), else 0
        precision p = ½·exp(−(e/0.05)²) + ½·(1 + cos ψ)/2
        stability k = exp(−(σ_r² + σ_p²)/0.08²)
        f_WG      = 0.4·s + 0.35·p + 0.25·k,

    and f_WG = 0 if the approach did not run, fell, or the experiment failed. A timed-out approach
    keeps its precision and stability parts, so learning still sees which way is better.
    """

    name = "approach"
    world = "soccer"
    role = "approach"
    doc = "f_WG: time to reach the ball, ball-relative pose and alignment at the end, trunk stability"
    measurements = {
        "ready_distance": measurement("m", "the ball's distance from the ready point at the end", low=0, high=FIELD_SPAN),
        "heading_error_to_goal": HEADING,
        "roll_std": measurement("rad", "standard deviation of the trunk's roll over the phase", low=0, high=math.pi),
        "pitch_std": measurement("rad", "standard deviation of the trunk's pitch over the phase", low=0, high=math.pi),
    }

    def score(self, trace: Trace) -> float:
        phase = trace.finished("approach")
        if phase is None:
            return 0.0
        d = phase.data
        duration = phase.end_time - phase.start_time
        speed = max(0.0, 1.0 - duration / d["timeout"]) if phase.outcome == "done" else 0.0
        precision = 0.5 * math.exp(-((d["ready_distance"] / READY_SIGMA) ** 2))
        precision += 0.25 * (1.0 + math.cos(d["heading_error_to_goal"]))
        stability = math.exp(-(d["roll_std"] ** 2 + d["pitch_std"] ** 2) / SWAY_SIGMA**2)
        value = SPEED_WEIGHT * speed + PRECISION_WEIGHT * precision + STABILITY_WEIGHT * stability
        return min(1.0, max(0.0, value)) if math.isfinite(value) else 0.0
