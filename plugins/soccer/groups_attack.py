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

Each parameter's bounds are its search window around a nominal value (a designer's range, so
that the paper's ε = 0.1·Δ is a few degrees); the servo ranges are clip limits inside the world.
The initial values are the first try ⁰X (paper §5: a hand-made start, well below what learning
finds): the tuned dive with its widest swings held back (``first_try_kick_deg``); ``named_starts()``
gives the tuned start (``start.from=tuned``, the dive as written) and the reference kick
(``start.from=reference``). See docs/soccer-world.md, "Search windows" and "Starts".
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from pgrc.params import Parameter, ParameterGroup

_D = math.radians

#: Θ_BC windows: a designer's range around each nominal value (docs/soccer-world.md, "Search
#: windows"); the chin tilt's window ends at the tilt1 servo limit (−75°), which the world clips.
CONTROL_PARAMETERS = (
    Parameter("slow_distance", 0.05, 0.30, 0.15, doc="d_s: translation ∝ ball distance inside it (m)"),
    Parameter("rotation_gain", 1.0, 3.0, 2.0, doc="k_ω: turn command per rad of angle error"),
    Parameter("turn_rate", 0.3, 0.8, 0.5, doc="ω_max: largest turn command while controlling"),
    Parameter("chin_tilt", _D(-75.0), _D(-55.0), _D(-65.0), doc="neck tilt1 holding the ball under the chin (rad)"),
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

#: Servo ranges (deg) per joint suffix (ERS-7, ``robot.JOINT_RANGE_DEG``; front J1 −115…130 cut at
#: 100, beyond which the paw hits the chest). They are not the search bounds: a window is cut to
#: them, and the world clips every target to the servo range anyway.
SERVO_RANGE_DEG = {
    "tilt1": (-75.0, 0.0),
    "pan": (-88.0, 88.0),
    "tilt2": (-15.0, 45.0),
    "fl_j1": (-115.0, 100.0),
    "fl_j3": (-25.0, 122.0),
    "fr_j1": (-115.0, 100.0),
    "fr_j3": (-25.0, 122.0),
}

#: Half-width (deg) of the search window around a keyframe's nominal angle: ±25° gives
#: ε = 0.1·Δ = 5° per joint (a designer's "a few degrees"), where the servo ranges gave 7.5–21.5°.
KICK_WINDOW_DEG = 25.0
#: Half-width (s) of the window around each nominal hold time: ε = 0.03 s.
HOLD_WINDOW_S = 0.15

#: The tuned dive (deg), each keyframe's window center and ``start.from=tuned``: the dive described
#: in words — k1 crouch behind the ball with the head keeping the trap, k2 rear up with the legs
#: reaching forward, k3 drop with the neck fully down on the ball — written down as a designer would
#: (round 5–10° values, left and right legs alike, pan 0: B6 sweeps around it, both holds 0.4 s)
#: and polished over many sessions at the simulator: it sits within a few percent of the best
#: points found. The first try ⁰X (below) is where learning starts.
KICK_NOMINAL_DEG = {
    1: {"tilt1": -65.0, "pan": 0.0, "tilt2": 30.0, "fl_j1": -60.0, "fl_j3": 100.0, "fr_j1": -60.0, "fr_j3": 100.0},
    2: {"tilt1": -20.0, "pan": 0.0, "tilt2": 40.0, "fl_j1": 80.0, "fl_j3": -10.0, "fr_j1": 80.0, "fr_j3": -10.0},
    3: {"tilt1": -75.0, "pan": 0.0, "tilt2": 0.0, "fl_j1": 80.0, "fl_j3": 110.0, "fr_j1": 80.0, "fr_j3": 110.0},
}
KICK_NOMINAL_HOLDS = {"hold_1": 0.4, "hold_2": 0.4}  # s

#: The reference kick (deg), ``start.from=reference``: the best kick known in this world, searched
#: (not hand-tuned) by a CMA-ES over a symmetric "dive" family (12 joint angles, the front legs
#: alike, an asymmetry of k3's J1, two holds) on B5's f_BK counted only when the head strikes
#: (``kick_motion.BallWatch``), minus 0.5 per fall, from the S1/S4 control end states (seeds 0-11);
#: then a (1+8) evolution strategy on all 23 values for B5 and B6 (seeds 0-15). The kick it found:
#: k1 (0.46 s) the head keeps the trap, the front legs swing back with the knees folded: the chest
#: crouches behind the ball; k2 (0.37 s) neck up, nose up, front legs reaching forward and
#: straight: the chest rears up; k3 neck fully down, nose level, front legs folded forward: the
#: chest drops and the head front comes down on the ball's back (head strikes in 100 % of kicks,
#: ≈ 0.9 m of roll). Every value lies inside the windows around the nominal kick
#: (``tests/test_start.py``). B6's sweep constants and B7's schedule (``behaviors/kicks.py``) were
#: searched with these keyframes.
KICK_REFERENCE_DEG = {
    1: {"tilt1": -65.41, "pan": 0.0, "tilt2": 37.16, "fl_j1": -69.93, "fl_j3": 104.22, "fr_j1": -64.97, "fr_j3": 108.43},
    2: {"tilt1": -18.66, "pan": 12.1, "tilt2": 41.43, "fl_j1": 90.76, "fl_j3": -13.48, "fr_j1": 94.26, "fr_j3": -20.34},
    3: {"tilt1": -75.0, "pan": 4.92, "tilt2": -2.17, "fl_j1": 100.0, "fl_j3": 112.44, "fr_j1": 61.18, "fr_j3": 113.43},
}
KICK_REFERENCE_HOLDS = {"hold_1": 0.4633, "hold_2": 0.3694}  # s
_HOLD_LIMITS = (0.05, 0.8)  # s: what the kick player accepts

#: The first try's rule (docs/soccer-world.md, "Starts"): a person writing the dive for the first
#: time keeps the widest swings short of the servos' ends — the two head tilts and the front legs'
#: rotators J1, in every keyframe, pulled this share of their window toward the middle of the
#: joint's servo range; knees, pan and holds as written.
FIRST_TRY_SHARE = 0.3
FIRST_TRY_JOINTS = ("tilt1", "tilt2", "fl_j1", "fr_j1")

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


def kick_window_deg(suffix: str, nominal: float) -> tuple[float, float]:
    """The search window (deg) of a keyframe joint: nominal ± KICK_WINDOW_DEG cut to the servo range."""
    lo, hi = SERVO_RANGE_DEG[suffix]
    return max(lo, nominal - KICK_WINDOW_DEG), min(hi, nominal + KICK_WINDOW_DEG)


def first_try_kick_deg() -> dict[int, dict[str, float]]:
    """The first try's keyframes (deg): the tuned dive with ``FIRST_TRY_JOINTS`` moved
    ``FIRST_TRY_SHARE`` of their window toward the middle of their servo range (never past it,
    never out of the window)."""
    out = {}
    for k, pose in KICK_NOMINAL_DEG.items():
        out[k] = dict(pose)
        for suffix in FIRST_TRY_JOINTS:
            nominal = pose[suffix]
            lo, hi = kick_window_deg(suffix, nominal)
            middle = sum(SERVO_RANGE_DEG[suffix]) / 2
            step = min(FIRST_TRY_SHARE * (hi - lo), abs(middle - nominal))
            out[k][suffix] = min(hi, max(lo, nominal + math.copysign(step, middle - nominal)))
    return out


def _kick_parameters() -> tuple[Parameter, ...]:
    out = []
    first = first_try_kick_deg()
    for k in (1, 2, 3):
        for suffix, _joint in KICK_JOINTS:
            nominal = KICK_NOMINAL_DEG[k][suffix]
            lo, hi = kick_window_deg(suffix, nominal)
            out.append(Parameter(f"k{k}_{suffix}", _D(lo), _D(hi), _D(first[k][suffix]),
                                 doc=f"keyframe {k} ({_STAGE[k]}): {_JOINT_DOC[suffix]} (rad)"))
    for name in ("hold_1", "hold_2"):
        nominal = KICK_NOMINAL_HOLDS[name]
        lo, hi = max(_HOLD_LIMITS[0], nominal - HOLD_WINDOW_S), min(_HOLD_LIMITS[1], nominal + HOLD_WINDOW_S)
        out.append(Parameter(name, lo, hi, nominal, doc=f"time keyframe {name[-1]} is held (s)"))
    return tuple(out)


KICK_PARAMETERS = _kick_parameters()

KICK_GROUP = ParameterGroup(
    name="kick",
    world="soccer",
    parameters=KICK_PARAMETERS,
    doc="Θ_BK: 3 keyframes × (tilt1, pan, tilt2, front J1/J3 left and right) + 2 hold times",
)


def reference_kick() -> dict[str, float]:
    """{short name: raw value} of the reference kick (rad, s)."""
    out = {f"k{k}_{s}": _D(KICK_REFERENCE_DEG[k][s]) for k in (1, 2, 3) for s, _ in KICK_JOINTS}
    out.update(KICK_REFERENCE_HOLDS)
    return out


def tuned_kick() -> dict[str, float]:
    """{short name: raw value} of the tuned dive (rad, s): every keyframe angle at its window's center."""
    out = {f"k{k}_{s}": _D(KICK_NOMINAL_DEG[k][s]) for k in (1, 2, 3) for s, _ in KICK_JOINTS}
    out.update(KICK_NOMINAL_HOLDS)
    return out


def named_starts() -> dict[str, dict[str, float]]:
    """The soccer world's named start points, {name: {qualified parameter: raw value}}, on top of
    the groups' initial values (``start.from=NAME``; ``default`` is the first try ⁰X). ``tuned``:
    the tuned dive (the start of earlier versions, within a few percent of the best points found);
    ``reference``: the kick searched in an earlier world (the gait and control keep their initial
    values in both); ``best_S1`` .. ``best_S5`` and ``best``: ``best_known_starts()``."""
    return {"tuned": {f"kick.{n}": v for n, v in tuned_kick().items()},
            "reference": {f"kick.{n}": v for n, v in reference_kick().items()},
            **best_known_starts()}


#: The best point known per strategy over its whole chain, searched by experiments/search_best.py
#: (docs/soccer-world.md, "The best points known"): a data file the world ships.
BEST_KNOWN = Path(__file__).with_name("best_known.json")


def best_known_starts(path: Path = BEST_KNOWN) -> dict[str, dict[str, float]]:
    """``best_S1`` .. ``best_S5``: each strategy's best point known (every gait, control and kick
    value its chain reads; the rest keep the first try's), and ``best``: the best strategy's.
    None without the data file."""
    if not path.is_file():
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    out = {f"best_{s}": {n: float(v) for n, v in row["params"].items()} for s, row in data["strategies"].items()}
    if data.get("best") in data["strategies"]:
        out["best"] = dict(out[f"best_{data['best']}"])
    return out


def default_values(group: ParameterGroup) -> dict[str, float]:
    """{short name: initial value} of a group."""
    return {p.name: p.init for p in group.parameters}
