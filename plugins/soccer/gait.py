"""The walking engine: a trot with a half-ellipse swing locus, omnidirectional, with 3-DOF leg IK.

No mujoco here: the engine turns a walk command and the 11 gait parameters (paper Θ_WG, after
Kohl & Stone without the skew multiplier) into 12 leg joint targets per control tick.

**Trot.** Diagonal pairs (FL, RR) and (FR, RL) run half a cycle apart. A leg's phase φ ∈ [0, 1)
advances by dt/T. For φ < β the paw is on the ground and moves against the stride vector s_i at
constant speed, p ← p − s_i·dt/(β·T); for φ ≥ β it swings from where it lifted off, p₀, to the
next touchdown point +s_i/2 along a half ellipse: with σ = (φ − β)/(1 − β),

    p_xy = p₀ + (s_i/2 − p₀)·(1 − cos πσ)/2,    z = h·sin πσ.

The body then moves by about s_i per stance, i.e. at |s_i|/(β·T).

**Omnidirectional command** (rUNSWift style). (v_x, v_y, ω) ∈ [−1, 1]³ gives leg i, with neutral
paw position (x_i, y_i) and r_max = max_i |(x_i, y_i)|, the stride

    s_i = L·(v_x, k_y·v_y) + ω·L·(−y_i, x_i)/r_max,

scaled down uniformly when max_i |s_i| > L (k_y = 0.7: lateral steps are shorter).

**Stance.** Neutral paw positions in the trunk frame: front (+65 mm + x_front, ±(67 mm + lat_front),
−(h_front − r_paw)), rear likewise with the rear parameters; h is the shoulder (hip) height above
the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import acos as _acos, atan2 as _atan2, cos as _cos, pi as _pi, sin as _sin, sqrt as _sqrt

import numpy as np

from pgrc.params import Parameter, ParameterGroup

from .robot import LEG_SIGNS, RobotGeometry

#: Paper Θ_WG: 11 gait parameters. The initial values are the hand-tuned start: the first starting
#: values tried (x offsets 0.05/−0.01, lateral 0.01/0.01, heights 0.10/0.11, swing 0.015/0.02)
#: rocked about the diagonal support line and walked only ~0.09 m/s on this model; a short random +
#: local search (swing 0.025, x offsets 0.06/−0.025, front lateral 0.03, front height 0.115) gives
#: ~0.21 m/s without falls (experiments/measure_gait.py), and T = 0.4 s would reach ~0.27 m/s: room
#: for the learning to find. The bounds are the search windows a designer would use around them
#: (docs/soccer-world.md, "Search windows"): ε = 0.1·Δ is 0.03 s of period, 6 mm of stride, 3 mm
#: of swing, 5–6 mm of stance; the leg IK and the servo ranges are the physical limits, inside
#: the world (an unreachable paw target is clamped by ``leg_ik``, a joint target by the servo).
GAIT_PARAMETERS = (
    Parameter("period", 0.25, 0.65, 0.5, doc="T: duration of one step cycle (s)"),
    Parameter("ground_fraction", 0.45, 0.70, 0.55, doc="β: fraction of the cycle a paw is on the ground"),
    Parameter("max_stride", 0.03, 0.09, 0.06, doc="L: stride at full command (m)"),
    Parameter("swing_height_front", 0.01, 0.04, 0.025, doc="front paw lift (m)"),
    Parameter("swing_height_rear", 0.01, 0.04, 0.025, doc="rear paw lift (m)"),
    Parameter("front_x_offset", 0.03, 0.08, 0.06, doc="front paws ahead of the shoulders (m)"),
    Parameter("rear_x_offset", -0.055, 0.005, -0.025, doc="rear paws ahead of the hips (m)"),
    Parameter("front_lateral_offset", 0.005, 0.055, 0.03, doc="front paws outside the shoulders (m)"),
    Parameter("rear_lateral_offset", -0.015, 0.035, 0.01, doc="rear paws outside the hips (m)"),
    Parameter("front_height", 0.09, 0.125, 0.115, doc="shoulder height above the ground (m)"),
    Parameter("rear_height", 0.085, 0.13, 0.11, doc="hip height above the ground (m)"),
)

GAIT_GROUP = ParameterGroup(
    name="gait",
    world="soccer",
    parameters=GAIT_PARAMETERS,
    doc="Θ_WG: trot period, ground fraction, stride, swing heights, stance offsets and heights",
)


def default_gait() -> dict[str, float]:
    """{short name: initial value} of the gait group."""
    return {p.name: p.init for p in GAIT_PARAMETERS}


LATERAL_STRIDE_SCALE = 0.7  # k_y


# -- kinematics ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class LegKinematics:
    """Constant geometry of the four legs: arrays for the vectorized FK, floats for the per-leg IK."""

    shoulder: np.ndarray  # (4, 3) joint positions in the trunk frame
    sign: np.ndarray  # (4, 3) mirror (s_x, s_y, 1): canonical = sign·(p − shoulder)
    thigh: float
    shin: np.ndarray  # (4,)
    shoulder_list: tuple  # the same as plain floats, for the per-tick path
    sign_list: tuple
    shin_list: tuple

    @classmethod
    def of(cls, g: RobotGeometry) -> "LegKinematics":
        shoulder = np.array([g.shoulder(i) for i in range(4)], float)
        sign = np.array([(sx, sy, 1.0) for sx, sy in LEG_SIGNS], float)
        shin = np.array([g.shin(i) for i in range(4)], float)
        return cls(shoulder, sign, g.thigh, shin, tuple(map(tuple, shoulder.tolist())), tuple(map(tuple, sign.tolist())), tuple(shin.tolist()))


def leg_fk(kin: LegKinematics, q: np.ndarray) -> np.ndarray:
    """Paw centers (4, 3) in the trunk frame for joint angles q (4, 3) = (J1, J2, J3) per leg.

    Canonical chain: v = (l₂ sin q₃, 0, −l₁ − l₂ cos q₃); J2 turns v about x, J1 about −y:
    x = v_x cos q₁ − (cos q₂·v_z) sin q₁,  y = −sin q₂·v_z,  z = v_x sin q₁ + (cos q₂·v_z) cos q₁.
    """
    q1, q2, q3 = q[:, 0], q[:, 1], q[:, 2]
    vx = kin.shin * np.sin(q3)
    vz = -kin.thigh - kin.shin * np.cos(q3)
    w = np.cos(q2) * vz
    canon = np.stack([vx * np.cos(q1) - w * np.sin(q1), -np.sin(q2) * vz, vx * np.sin(q1) + w * np.cos(q1)], axis=1)
    return canon * kin.sign + kin.shoulder


def leg_ik(kin: LegKinematics, leg: int, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(J1, J2, J3) placing leg ``leg``'s paw center at (x, y, z), trunk frame; inverse of ``leg_fk``.

    In canonical leg coordinates p = (x_c, y_c, z_c) (module ``robot``):
    cos q₃ = (|p|² − l₁² − l₂²)/(2 l₁ l₂), q₃ ≥ 0;  v_x = l₂ sin q₃,  w = −√(x_c² + z_c² − v_x²);
    q₂ = atan2(y_c, −w);  q₁ = atan2(z_c, x_c) − atan2(w, v_x).
    Unreachable targets are clamped to the nearest reachable distance. Plain floats: for four
    legs this is ~4× faster than numpy on (4, 3) arrays, and it runs every control tick.
    """
    sx, sy, _ = kin.sign_list[leg]
    ox, oy, _ = kin.shoulder_list[leg]
    l1, l2 = kin.thigh, kin.shin_list[leg]
    xc, yc = sx * (x - ox), sy * (y - oy)
    xz2 = xc * xc + z * z
    c3 = (xz2 + yc * yc - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    c3 = 1.0 if c3 > 1.0 else (-1.0 if c3 < -1.0 else c3)
    vx = l2 * _sqrt(1.0 - c3 * c3)
    w = -_sqrt(max(xz2 - vx * vx, 1e-12))
    return _atan2(z, xc) - _atan2(w, vx), _atan2(yc, -w), _acos(c3)


def legs_ik(kin: LegKinematics, paws: np.ndarray) -> np.ndarray:
    """Joint angles (4, 3) for paw centers (4, 3) in the trunk frame (``leg_ik`` per leg)."""
    return np.array([leg_ik(kin, i, *map(float, paws[i])) for i in range(4)])


# -- the trot -----------------------------------------------------------------------------------


def neutral_paws(g: RobotGeometry, gait: dict[str, float]) -> np.ndarray:
    """Neutral paw centers (4, 3) in the trunk frame from the stance parameters."""
    out = np.zeros((4, 3))
    for i, (sx, sy) in enumerate(LEG_SIGNS):
        front = sx > 0
        dx = gait["front_x_offset"] if front else gait["rear_x_offset"]
        dy = gait["front_lateral_offset"] if front else gait["rear_lateral_offset"]
        h = gait["front_height"] if front else gait["rear_height"]
        shx, shy, _ = g.shoulder(i)
        out[i] = (shx + dx, shy + sy * dy, -(h - g.paw_radius))
    return out


def check_gait(gait: dict[str, float]) -> None:
    """Raise ValueError if a gait parameter is missing or not a finite number."""
    for p in GAIT_PARAMETERS:
        v = gait.get(p.name)
        if v is None or not math.isfinite(float(v)):
            raise ValueError(f"gait.{p.name}={v!r} must be a finite number")
    if not (gait["period"] > 0 and 0 < gait["ground_fraction"] < 1):
        raise ValueError(f"gait.period={gait['period']} must be > 0 and gait.ground_fraction in (0, 1)")


class TrotGait:
    """Trot walking engine: ``command(vx, vy, w)`` then ``step(dt)`` → 12 joint targets each tick.

    The per-tick path (``step``) works on plain floats per leg, allocation-light: it is the
    controller's whole cost beside the physics (``experiments/bench_world.py``).
    """

    def __init__(self, geometry: RobotGeometry = RobotGeometry()) -> None:
        self.geometry = geometry
        self.kin = LegKinematics.of(geometry)
        self.q = [0.0] * 12  # joint targets of the last step, (J1, J2, J3) × (FL, FR, RL, RR)
        self.configure(default_gait())

    def configure(self, gait: dict[str, float]) -> None:
        """Set the 11 gait parameters (raw units) and restart the cycle at the neutral stance."""
        check_gait(gait)
        self.params = {p.name: float(gait[p.name]) for p in GAIT_PARAMETERS}
        self.period = self.params["period"]
        self.beta = self.params["ground_fraction"]
        self.max_stride = self.params["max_stride"]
        self.neutral = neutral_paws(self.geometry, self.params)
        self._neutral = self.neutral.tolist()
        front = [sx > 0 for sx, _ in LEG_SIGNS]
        self._lift = [self.params["swing_height_front"] if f else self.params["swing_height_rear"] for f in front]
        xy = self.neutral[:, :2]
        r_max = float(np.hypot(xy[:, 0], xy[:, 1]).max())
        self._turn_dir = [(-float(y) / r_max, float(x) / r_max) for x, y in xy]
        self.reset()

    def __deepcopy__(self, memo: dict) -> "TrotGait":
        """A copy whose cycle state (phases, paw offsets, lift-off points, strides, last targets) is
        its own; the geometry, kinematics and per-gait constants (never changed in place) are shared."""
        new = object.__new__(type(self))
        memo[id(self)] = new
        new.__dict__.update(self.__dict__)
        new.q, new.phase = list(self.q), list(self.phase)
        new._offset = [list(o) for o in self._offset]
        new._liftoff = [list(o) for o in self._liftoff]
        new._stride = [list(o) for o in self._stride]
        new.params = dict(self.params)
        return new

    def _leg_constants(self) -> tuple:
        """Per leg, what ``step`` needs of ``leg_ik`` and ``_paw`` (the same floats they use)."""
        kin, out = self.kin, []
        for i in range(4):
            sx, sy, _ = kin.sign_list[i]
            ox, oy, _ = kin.shoulder_list[i]
            l1, l2 = kin.thigh, kin.shin_list[i]
            out.append((sx, sy, ox, oy, l2, l1 * l1, l2 * l2, 2.0 * l1 * l2, self._neutral[i], self._lift[i]))
        return tuple(out)

    def reset(self) -> None:
        """Paws at the neutral stance, pair (FL, RR) at the start of stance, (FR, RL) half a cycle on."""
        self._legs = self._leg_constants()
        self.phase = [0.0, 0.5, 0.5, 0.0]
        self._offset = [[0.0, 0.0] for _ in range(4)]  # paw xy relative to neutral
        self._liftoff = [[0.0, 0.0] for _ in range(4)]
        self.command(0.0, 0.0, 0.0)

    def command(self, vx: float, vy: float, w: float) -> None:
        """Set the walk command (each clipped to [−1, 1]): per-leg strides s_i (module docstring)."""
        vx = -1.0 if vx < -1.0 else (1.0 if vx > 1.0 else float(vx))
        vy = -1.0 if vy < -1.0 else (1.0 if vy > 1.0 else float(vy))
        w = -1.0 if w < -1.0 else (1.0 if w > 1.0 else float(w))
        L = self.max_stride
        fx, fy, wl = L * vx, L * LATERAL_STRIDE_SCALE * vy, w * L
        # per leg s_i = (fx, fy) + wl·turn_i, unrolled (every tick while walking); peak2 = max |s_i|²
        (t0x, t0y), (t1x, t1y), (t2x, t2y), (t3x, t3y) = self._turn_dir
        s0x, s0y, s1x, s1y = fx + wl * t0x, fy + wl * t0y, fx + wl * t1x, fy + wl * t1y
        s2x, s2y, s3x, s3y = fx + wl * t2x, fy + wl * t2y, fx + wl * t3x, fy + wl * t3y
        peak2 = max(s0x * s0x + s0y * s0y, s1x * s1x + s1y * s1y, s2x * s2x + s2y * s2y, s3x * s3x + s3y * s3y)
        if peak2 > L * L:
            k = L / _sqrt(peak2)
            self._stride = [[s0x * k, s0y * k], [s1x * k, s1y * k], [s2x * k, s2y * k], [s3x * k, s3y * k]]
        else:
            self._stride = [[s0x, s0y], [s1x, s1y], [s2x, s2y], [s3x, s3y]]
        self.cmd = (vx, vy, w)

    def body_speed(self) -> float:
        """Nominal forward speed at full command, L/(β·T) (m/s)."""
        return self.max_stride / (self.beta * self.period)

    def _paw(self, i: int, old: float, new: float, dt: float) -> tuple[float, float, float]:
        """Advance leg i's paw from phase ``old`` to ``new``; its target (trunk frame)."""
        beta, off, stride = self.beta, self._offset[i], self._stride[i]
        n = self._neutral[i]
        if new < beta:  # stance: slide against the stride
            k = dt / (beta * self.period)
            off[0] -= stride[0] * k
            off[1] -= stride[1] * k
            return n[0] + off[0], n[1] + off[1], n[2]
        lift = self._liftoff[i]
        if old < beta:  # lift-off this tick
            lift[0], lift[1] = off[0], off[1]
        sigma = (new - beta) / (1.0 - beta)
        b = 0.5 - 0.5 * _cos(_pi * sigma)
        off[0] = lift[0] + (0.5 * stride[0] - lift[0]) * b
        off[1] = lift[1] + (0.5 * stride[1] - lift[1]) * b
        return n[0] + off[0], n[1] + off[1], n[2] + self._lift[i] * _sin(_pi * sigma)

    def step(self, dt: float) -> list[float]:
        """Advance the cycle by dt; the 12 joint targets (a list reused between calls).

        ``_paw`` then ``leg_ik`` per leg, inlined with the same float operations in the same order
        (bit for bit the same targets, ``tests/test_soccer_world.py``): this runs every tick."""
        inc, q, ph = dt / self.period, self.q, self.phase
        beta = self.beta
        k = dt / (beta * self.period)
        offsets, strides, liftoffs = self._offset, self._stride, self._liftoff
        for i in range(4):
            sx, sy, ox, oy, l2, l1sq, l2sq, l12, n, h = self._legs[i]
            old = ph[i]
            new = old + inc
            if new >= 1.0:
                new -= 1.0
            ph[i] = new
            off, stride = offsets[i], strides[i]
            if new < beta:  # stance: slide against the stride
                off[0] -= stride[0] * k
                off[1] -= stride[1] * k
                z = n[2]
            else:
                lift = liftoffs[i]
                if old < beta:  # lift-off this tick
                    lift[0], lift[1] = off[0], off[1]
                sigma = (new - beta) / (1.0 - beta)
                b = 0.5 - 0.5 * _cos(_pi * sigma)
                off[0] = lift[0] + (0.5 * stride[0] - lift[0]) * b
                off[1] = lift[1] + (0.5 * stride[1] - lift[1]) * b
                z = n[2] + h * _sin(_pi * sigma)
            # leg_ik(kin, i, n[0] + off[0], n[1] + off[1], z)
            xc, yc = sx * (n[0] + off[0] - ox), sy * (n[1] + off[1] - oy)
            xz2 = xc * xc + z * z
            c3 = (xz2 + yc * yc - l1sq - l2sq) / l12
            c3 = 1.0 if c3 > 1.0 else (-1.0 if c3 < -1.0 else c3)
            vx = l2 * _sqrt(1.0 - c3 * c3)
            w = xz2 - vx * vx
            w = -_sqrt(w if w > 1e-12 else 1e-12)
            j = 3 * i
            q[j] = _atan2(z, xc) - _atan2(w, vx)
            q[j + 1] = _atan2(yc, -w)
            q[j + 2] = _acos(c3)
        return q

    def paw_targets(self) -> np.ndarray:
        """Current paw targets (4, 3) in the trunk frame (from the offsets and phases)."""
        return leg_fk(self.kin, np.array(self.q).reshape(4, 3))

    def stance_angles(self) -> np.ndarray:
        """Joint angles (4, 3) of the neutral stance."""
        return legs_ik(self.kin, self.neutral)
