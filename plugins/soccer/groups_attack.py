"""The ball-control and kick parameter groups of the soccer world (paper Θ_BC, 4, and Θ_BK, 23).

No mujoco here: plugin discovery imports this module.

**control** (Θ_BC) is read by both control behaviors (``pgrc_plugins.behaviors.soccer.control``): the
translation slows ∝ ball distance inside ``slow_distance``, the rotation ∝ the robot–ball (B4) or
heading (B3) angle with ``rotation_gain``, capped by ``turn_rate``; ``chin_tilt`` is the neck tilt
(tilt1) that holds the ball under the chin.

**kick** (Θ_BK) is read by the three head kicks (``pgrc_plugins.behaviors.soccer.kicks``): three keyframes
k1 (wind-up), k2 (strike), k3 (follow-through) of 7 joints each — head tilt1, pan, tilt2 and the
front legs' J1 (rotator) and J3 (knee), left and right — and two timings: how long k1 and k2 are
held before the next keyframe is commanded; k3 is held until the ball has rolled out. Angles are
servo targets in radians; the servos move toward them at their speed limits. The back legs stay
in the gait's stance. Each kick reads the same numbers its own way (see the kick classes): B5 keeps
the pan at 0, B6 adds its own pan sweep around the keyframes' pan, B7 adds a lateral sweep.

Defaults were hand-tuned with ``experiments/measure_strategies.py`` so that the five strategies
start from near fitnesses (paper §5: one hand-tuned start set ⁰X for all strategies).
"""

from __future__ import annotations

import math

from pgrc.params import Parameter, ParameterGroup

_D = math.radians

CONTROL_PARAMETERS = (
    Parameter("slow_distance", 0.05, 0.40, 0.15, doc="d_s: translation ∝ ball distance inside it (m)"),
    Parameter("rotation_gain", 0.5, 4.0, 2.0, doc="k_ω: turn command per rad of angle error"),
    Parameter("turn_rate", 0.2, 1.0, 0.5, doc="ω_max: largest turn command while controlling"),
    Parameter("chin_tilt", _D(-75.0), _D(-40.0), _D(-65.0), doc="neck tilt1 holding the ball under the chin (rad)"),
)

CONTROL_GROUP = ParameterGroup(
    name="control",
    world="soccer",
    parameters=CONTROL_PARAMETERS,
    doc="Θ_BC: slow-down distance, rotation gain, turn rate, chin tilt",
)

#: The 7 joints of a kick keyframe: short parameter suffix → SoccerWorld joint name.
KICK_JOINTS = (
    ("tilt1", "tilt1"),
    ("pan", "pan"),
    ("tilt2", "tilt2"),
    ("fl_j1", "FL_J1"),
    ("fl_j3", "FL_J3"),
    ("fr_j1", "FR_J1"),
    ("fr_j3", "FR_J3"),
)

#: Bounds (deg) per joint suffix: the servo ranges, legs narrowed to poses that keep the robot up.
_KICK_BOUNDS_DEG = {
    "tilt1": (-75.0, 0.0),
    "pan": (-88.0, 88.0),
    "tilt2": (-15.0, 45.0),
    "fl_j1": (-115.0, 100.0),
    "fl_j3": (-25.0, 122.0),
    "fr_j1": (-115.0, 100.0),
    "fr_j3": (-25.0, 122.0),
}

#: Start keyframes (deg), hand-tuned as the paper's ⁰X was, by search: a CMA-ES over a symmetric
#: "dive" family (12 joint angles, the front legs alike, an asymmetry of k3's J1, two holds) on B5's
#: f_BK counted only when the head strikes (``kick_motion.BallWatch``), minus 0.5 per fall, from the
#: S1/S4 control end states (seeds 0-11); then a (1+8) evolution strategy on all 23 values for B5
#: and B6 (seeds 0-15). The kick it found:
#: k1 (0.46 s) the head keeps the trap, the front legs swing back with the knees folded: the chest
#: crouches behind the ball; k2 (0.37 s) neck up, nose up, front legs reaching forward and
#: straight: the chest rears up; k3 neck fully down, nose level, front legs folded forward: the
#: chest drops and the head front comes down on the ball's back (head strikes in 100 % of kicks,
#: ≈ 0.9 m of roll). The pan column only matters to B6, which sweeps around it. Leg bounds are
#: the servo ranges (front J1 −115…130 cut at 100).
KICK_DEFAULTS_DEG = {
    1: {"tilt1": -65.41, "pan": 0.0, "tilt2": 37.16, "fl_j1": -69.93, "fl_j3": 104.22, "fr_j1": -64.97, "fr_j3": 108.43},
    2: {"tilt1": -18.66, "pan": 12.1, "tilt2": 41.43, "fl_j1": 90.76, "fl_j3": -13.48, "fr_j1": 94.26, "fr_j3": -20.34},
    3: {"tilt1": -75.0, "pan": 4.92, "tilt2": -2.17, "fl_j1": 100.0, "fl_j3": 112.44, "fr_j1": 61.18, "fr_j3": 113.43},
}
KICK_TIMING_DEFAULTS = {"hold_1": 0.4633, "hold_2": 0.3694}  # s
_TIMING_BOUNDS = (0.05, 0.8)

_JOINT_DOC = {
    "tilt1": "neck tilt1",
    "pan": "head pan",
    "tilt2": "head tilt2",
    "fl_j1": "front-left rotator J1",
    "fl_j3": "front-left knee J3",
    "fr_j1": "front-right rotator J1",
    "fr_j3": "front-right knee J3",
}
_STAGE = {1: "wind-up", 2: "strike", 3: "follow-through"}


def _kick_parameters() -> tuple[Parameter, ...]:
    out = []
    for k in (1, 2, 3):
        for suffix, _joint in KICK_JOINTS:
            lo, hi = _KICK_BOUNDS_DEG[suffix]
            init = min(hi, max(lo, KICK_DEFAULTS_DEG[k][suffix]))
            out.append(
                Parameter(f"k{k}_{suffix}", _D(lo), _D(hi), _D(init), doc=f"keyframe {k} ({_STAGE[k]}): {_JOINT_DOC[suffix]} (rad)")
            )
    out.append(Parameter("hold_1", *_TIMING_BOUNDS, KICK_TIMING_DEFAULTS["hold_1"], doc="time keyframe 1 is held (s)"))
    out.append(Parameter("hold_2", *_TIMING_BOUNDS, KICK_TIMING_DEFAULTS["hold_2"], doc="time keyframe 2 is held (s)"))
    return tuple(out)


KICK_PARAMETERS = _kick_parameters()

KICK_GROUP = ParameterGroup(
    name="kick",
    world="soccer",
    parameters=KICK_PARAMETERS,
    doc="Θ_BK: 3 keyframes × (tilt1, pan, tilt2, front J1/J3 left and right) + 2 hold times",
)


def default_values(group: ParameterGroup) -> dict[str, float]:
    """{short name: initial value} of a group."""
    return {p.name: p.init for p in group.parameters}
