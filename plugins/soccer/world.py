"""``SoccerWorld``: the MuJoCo soccer world that soccer behaviors act in.

A behavior sees the world through a few accessors and commands, all in the field frame of
``pgrc_plugins.soccer.field`` (origin = robot's nominal start, x = its initial heading, y left,
opponent goal centered at (0.5, 1.5) m):

- ``robot_pose()`` → (x, y, heading), ``ball_position()``, ``ball_velocity()``,
  ``ball_in_robot()`` → ball (x, y) in the robot frame (x forward, y left, origin at the trunk
  center), ``goal_center``, ``goal_in_robot()``, ``time``;
- ``walk(vx, vy, w)`` with each in [−1, 1] (the trot of ``gait.TrotGait``), ``stand()``;
- ``set_head(tilt1, pan, tilt2)``; ``set_joint_targets({"FL_J1": q, ...})`` holds the named joints
  at the given angles (the gait no longer drives them) until ``release_joints()``; every target
  goes through the servo speed limits.

Accessors (the clock ``time`` too) read a cache refreshed after every tick (and at reset): a
behavior that moves bodies or steps ``data`` itself must call ``mujoco.mj_forward`` and ``refresh()``. The engine's loop
calls ``tick()`` once per control tick (125 Hz, 4 physics steps of 2 ms by default), after the
behavior's ``act``. ``fault`` and ``ended()`` (``fallen``) tell it when to stop: a fall (trunk center lower than ``FALL_HEIGHT`` or its up axis
tilted more than 60°) ends the chain; a fault (MuJoCo warning, NaN/inf or absurd velocity) fails
the experiment.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

try:  # numpy's clip ufunc: one call (np.clip itself goes through Python)
    from numpy._core.umath import clip as _clip_ufunc
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _clip_ufunc

from pgrc.world import World

from .field import SceneOptions, scene_xml
from .gait import TrotGait
from .robot import BALL_CONTACT_GEOMS, HEAD_JOINTS, JOINT_NAMES, LEGS, joint_range, joint_speed

CONTROL_DT = 0.008  # s, AIBO's frame
FALL_HEIGHT = 0.05  # m, trunk center
FALL_UP_Z = 0.5  # cos 60°: trunk up axis vs vertical
MAX_SPEED = 50.0  # |qvel| above this (m/s or rad/s) means the simulation diverged
DEFAULT_HEAD = (0.0, 0.0, 0.0)  # tilt1, pan, tilt2 (rad)
SETTLE_TIME = 0.2  # s of standing before the clock of the first behavior starts

# The ball is "ready to be controlled" when its center is in a small window just in front of the
# chin, between the front paws' reach and the head: robot frame x ∈ READY_X ± READY_TOL_X,
# |y| ≤ READY_TOL_Y (and the robot still standing).
READY_X = 0.20  # m ahead of the trunk center (front paws reach ≈ 0.155 m + paw and ball radii)
READY_TOL_X = 0.04
READY_TOL_Y = 0.03

# A kick's ball is free (``SoccerWorld.ball_is_free``) beyond FREE_DISTANCE from the trunk center:
# the farthest robot geom, the head front with the neck fully down, is 0.26 m ahead of it, plus
# the ball's radius 0.042 m; and the trunk is still: slower than these (m/s, rad/s).
FREE_DISTANCE = 0.35
STILL_LINEAR = 0.1
STILL_ANGULAR = 1.0

#: mjtWarning names by index (mjWARN_INERTIA, ..., mjWARN_BADCTRL).
WARNING_NAMES = tuple(
    name for name, _ in sorted(mujoco.mjtWarning.__members__.items(), key=lambda kv: int(kv[1])) if name != "mjNWARNING"
)

_mj_step = mujoco.mj_step
_subtract, _add = np.subtract, np.add
_max_reduce, _add_reduce = np.maximum.reduce, np.add.reduce
_atan2, _asin, _cos, _sin, _hypot, _sqrt = math.atan2, math.asin, math.cos, math.sin, math.hypot, math.sqrt

_MODELS: dict[tuple[SceneOptions, bool], mujoco.MjModel] = {}  # the per-process model cache
_SETTLED: dict[tuple, tuple[np.ndarray, ...]] = {}  # settled start states (SpeedSettings.settle)
_SETTLED_MAX = 64  # entries kept (layer 1 learns the gait: each new gait is a new entry)


def compiled_model(opts: SceneOptions, robot: bool = True) -> mujoco.MjModel:
    """The compiled scene for ``opts``, compiled once per process (callers get a private copy);
    ``robot=False``: the field and ball alone (``field.scene_xml``)."""
    model = _MODELS.get((opts, robot))
    if model is None:
        model = _MODELS[opts, robot] = mujoco.MjModel.from_xml_string(scene_xml(opts, robot=robot))
    return copy.copy(model)


def wrap_angle(a: float) -> float:
    """a wrapped to (−π, π]."""
    return math.atan2(math.sin(a), math.cos(a))


def yaw_quat(heading: float) -> tuple[float, float, float, float]:
    return (math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2))


@dataclass(slots=True)
class TrunkStats:
    """Running sums of the trunk's roll and pitch over ticks (for the stability term)."""

    n: int = 0
    roll: float = 0.0
    roll2: float = 0.0
    pitch: float = 0.0
    pitch2: float = 0.0
    min_height: float = math.inf

    def add(self, roll: float, pitch: float, height: float) -> None:
        self.n += 1
        self.roll += roll
        self.roll2 += roll * roll
        self.pitch += pitch
        self.pitch2 += pitch * pitch
        if height < self.min_height:
            self.min_height = height

    def std(self) -> tuple[float, float]:
        """(σ_roll, σ_pitch) in rad."""
        if self.n == 0:
            return 0.0, 0.0
        vr = self.roll2 / self.n - (self.roll / self.n) ** 2
        vp = self.pitch2 / self.n - (self.pitch / self.n) ** 2
        return math.sqrt(max(vr, 0.0)), math.sqrt(max(vp, 0.0))


class SoccerWorld(World):
    """MjModel/MjData of the scene, the walking engine, the servos and the accessors behaviors use.

    As the engine's loop sees it (``pgrc.world.World``): ``time``, ``tick()`` (True when it set
    ``fault`` or ``fallen``), ``fault`` and ``ended()`` ("fell" once the robot fell)."""

    def __init__(self, options: SceneOptions = SceneOptions()) -> None:
        self.options = options
        self.speed = options.speed
        self.model = compiled_model(options)
        self.substeps = int(round(CONTROL_DT / options.timestep))  # physics steps per control tick
        if self.substeps < 1 or abs(self.substeps * options.timestep - CONTROL_DT) > 1e-9:
            raise ValueError(f"SceneOptions.timestep={options.timestep} must divide the control tick {CONTROL_DT} s")
        self.data = mujoco.MjData(self.model)
        self.gait = TrotGait(options.robot)
        self.goal_center = options.field.goal_center
        self.ready_x = READY_X
        self._ids()
        self._servo_arrays()
        self._base_friction = self.model.geom_friction.copy()
        self._base_pair_friction = self.model.pair_friction.copy()  # field.HeadBallContact's pairs

    # -- setup --------------------------------------------------------------------------------

    def _ids(self) -> None:
        m = self.model
        body = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)  # noqa: E731
        self.trunk_id, self.ball_id = body("trunk"), body("ball")
        self.body_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) or "world" for i in range(m.nbody)]
        jadr = lambda n: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]  # noqa: E731
        self.root_qpos, self.ball_qpos = jadr("root"), jadr("ball")
        self.root_qvel = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")]
        self.ball_qvel = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball")]
        self.joint_qpos = np.array([jadr(j) for j in JOINT_NAMES])
        geom = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        self.paw_geoms = np.array([geom(f"{leg}_paw") for leg in LEGS])
        self.floor_geom, self.ball_geom = geom("floor"), geom("ball")
        self.head_geoms = tuple(geom(n) for n in ("skull", "head_front"))  # the striking geoms: head_ball_gap
        root = m.body_rootid[m.geom_bodyid]
        self.robot_geom = root == self.trunk_id  # geoms of the robot (bool per geom id)
        self.geom_names = [m.geom(i).name or f"geom{i}" for i in range(m.ngeom)]
        self._probe_ball = False
        self._impulse: dict[str, np.ndarray] = {}
        self._force6 = np.zeros(6)
        self._coast: tuple[mujoco.MjModel, mujoco.MjData] | None = None  # the ball-only model
        self.coast_track: list[tuple[float, np.ndarray, np.ndarray]] = []  # (t, ball xyz, quat) per coasted tick
        if self.speed.probe == "sensor":
            adr = [m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"ball_{g}")] for g in BALL_CONTACT_GEOMS]
            n = len(BALL_CONTACT_GEOMS)
            if adr != list(range(adr[0], adr[0] + 3 * n, 3)):
                raise RuntimeError("SoccerWorld: the ball contact sensors are not contiguous in sensordata")
            self._sensor_force = self.data.sensordata[adr[0] : adr[0] + 3 * n].reshape(n, 3)  # a view
            self._force_sum = np.zeros((n, 3))
        self.chin_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "chin_tip")
        d = self.data  # views into MjData read every tick (cheaper than indexing each time)
        self._trunk_xmat, self._trunk_xpos = d.xmat[self.trunk_id], d.xpos[self.trunk_id]
        self._ball_xpos = d.xpos[self.ball_id]
        self._chin_xpos = d.site_xpos[self.chin_site]
        self._warnings = d.warning.number
        self._no_warnings = bytes(self._warnings.nbytes)
        self._ctrl, self._qpos, self._qvel = d.ctrl, d.qpos, d.qvel
        self._qvel_abs = np.zeros(m.nv)
        self._inline_noise = type(self)._next_noise is SoccerWorld._next_noise  # not overridden
        f = self.options.field
        self._goal_box = (f.goal_center[0], f.goal_center[1], f.goal_width / 2)
        self._ball_radius = f.ball_radius

    # -- snapshots (SpeedSettings.prefix == "cache") --------------------------------------------

    #: attributes set once per world (ids, names, constant arrays, scratch buffers): a snapshot
    #: shares them instead of copying them
    _CONSTANT_KEYS = frozenset({
        "substeps", "goal_center", "ready_x", "trunk_id", "ball_id", "body_names", "root_qpos", "ball_qpos",
        "root_qvel", "ball_qvel", "joint_qpos", "paw_geoms", "floor_geom", "ball_geom", "head_geoms", "robot_geom",
        "geom_names", "_force6", "chin_site", "_no_warnings", "_qvel_abs", "_inline_noise", "_goal_box",
        "_ball_radius", "_low", "_high", "_max_delta", "_min_delta", "_head_low", "_head_high",
        "_probe_sensor", "_base_friction", "_base_pair_friction", "_coast_geoms", "_spare_data",
    })

    def _state_keys(self) -> list[str]:
        """The attributes a snapshot copies: all but the MuJoCo objects, the views into MjData
        (numpy arrays that do not own their memory), which the MjData copy restores in place, and
        the per-world constants (``_CONSTANT_KEYS``)."""
        return [k for k, v in vars(self).items()
                if k not in self._CONSTANT_KEYS
                and not isinstance(v, (mujoco.MjModel, mujoco.MjData))
                and not (isinstance(v, np.ndarray) and not v.flags.owndata)
                and k not in ("_coast", "options", "speed")]

    def snapshot(self, *others: object) -> tuple:
        """This world's whole state (with ``others``, e.g. generators that share objects with it,
        copied in one go so that shared references stay shared). The MjData copy goes into a
        spare MjData when ``recycle`` gave one back (a new MjData allocates MuJoCo's arena: ~0.6 ms)."""
        spare = self.__dict__.setdefault("_spare_data", [])
        data = spare.pop() if spare else mujoco.MjData(self.model)
        mujoco.mj_copyData(data, self.model, self.data)
        state = {k: getattr(self, k) for k in self._state_keys()}
        model = (self.model.geom_friction.copy(), self.model.pair_friction.copy(), int(self.model.opt.disableflags))
        return data, model, copy.deepcopy((state, others))

    def recycle(self, snap: tuple) -> None:
        """A ``snapshot`` that will not be restored any more: its MjData serves the next one."""
        spare = self.__dict__.setdefault("_spare_data", [])
        if len(spare) < 4:
            spare.append(snap[0])

    def restore(self, snap: tuple) -> tuple:
        """Put the world back in a ``snapshot``'s state (the snapshot stays reusable); returns fresh
        copies of the ``others`` it was taken with."""
        data, (friction, pair_friction, flags), frozen = snap
        mujoco.mj_copyData(self.data, self.model, data)
        self.model.geom_friction[:] = friction
        self.model.pair_friction[:] = pair_friction
        self.model.opt.disableflags = flags
        state, others = copy.deepcopy(frozen)
        for k, v in state.items():
            setattr(self, k, v)
        return others

    def _servo_arrays(self) -> None:
        n = len(JOINT_NAMES)
        self._low = np.array([joint_range(j)[0] for j in JOINT_NAMES])
        self._high = np.array([joint_range(j)[1] for j in JOINT_NAMES])
        self._max_delta = np.array([joint_speed(j) * CONTROL_DT for j in JOINT_NAMES])
        self._min_delta = -self._max_delta
        self._head_low, self._head_high = self._low[12:].tolist(), self._high[12:].tolist()
        self._any_held = False
        self._probe_sensor = self.speed.probe == "sensor"
        self._desired = np.zeros(n)  # targets before the speed limit
        self._cmd = np.zeros(n)  # targets after it (what the servos receive, before noise)
        self._delta = np.zeros(n)
        self._held = np.zeros(12, bool)  # leg joints held by set_joint_targets
        self._bias = np.zeros(n)  # per-experiment servo calibration error
        self._noise = np.zeros((0, n))  # per-tick servo noise, drawn in blocks
        self._noise_std = 0.0
        self._noise_row = 0
        self._noise_rows = 0  # len(self._noise)
        self._rng: np.random.Generator | None = None

    def reset(
        self,
        gait: dict[str, float] | None = None,
        robot_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        ball_xy: tuple[float, float] = (0.5, 0.0),
        friction_scale: float = 1.0,
        servo_bias: np.ndarray | None = None,
        servo_noise: float = 0.0,
        rng: np.random.Generator | None = None,
        settle: float = SETTLE_TIME,
    ) -> None:
        """Start an experiment: robot standing at ``robot_pose``, ball at rest, clock at 0.

        ``friction_scale`` multiplies the sliding friction of paws, floor and ball (and the ball's
        rolling friction), in the head–ball contact pairs too; ``servo_bias`` (15,) is added to every servo target; ``servo_noise`` is
        the σ (rad) of fresh Gaussian noise per tick, drawn from ``rng``.
        """
        if servo_noise > 0 and rng is None:
            raise ValueError("SoccerWorld.reset: servo_noise > 0 needs an rng to draw it from")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._apply_friction(friction_scale)
        self.gait.configure(gait if gait is not None else self.gait.params)
        stance = self.gait.stance_angles().ravel()
        self._desired[:12] = stance
        self._desired[12:] = DEFAULT_HEAD
        np.clip(self._desired, self._low, self._high, out=self._desired)
        self._cmd[:] = self._desired
        self.release_joints()
        self._walking = False
        self._bias[:] = 0.0 if servo_bias is None else servo_bias
        self._noise_std, self._rng, self._noise_row = float(servo_noise), rng, 0
        self._noise = np.zeros((0, len(JOINT_NAMES)))
        self._noise_rows = 0
        x, y, heading = robot_pose
        height = max(self.gait.params["front_height"], self.gait.params["rear_height"]) + 0.003
        d.qpos[self.root_qpos : self.root_qpos + 7] = (x, y, height, *yaw_quat(heading))
        d.qpos[self.joint_qpos] = self._cmd
        r = self.options.field.ball_radius
        d.qpos[self.ball_qpos : self.ball_qpos + 7] = (ball_xy[0], ball_xy[1], r, 1, 0, 0, 0)
        d.ctrl[:] = self._cmd
        mujoco.mj_forward(m, d)
        self.refresh()
        self.fallen, self.fault, self._ticks = False, "", 0
        self.probe_ball_contacts(False)
        self.coast_track = []
        self.stats = TrunkStats()
        if self.speed.settle == "restore":
            self._restore_settled(settle, robot_pose, friction_scale)
        else:
            self._settle(settle)
        self.place_ball(*ball_xy)
        self.stats = TrunkStats()

    def _settle(self, duration: float) -> None:
        """Let the robot stand on its paws (ticks of the controller), then zero the clock."""
        for _ in range(int(round(duration / CONTROL_DT))):
            self.tick()
        self.data.time = 0.0
        self._time = 0.0

    def _restore_settled(self, duration: float, pose: tuple[float, float, float], friction_scale: float) -> None:
        """``SpeedSettings.settle == "restore"``: the state ``_settle`` reaches from the nominal start
        (pose 0, friction 1, no servo bias or noise), simulated once per gait and settle time, moved
        to ``pose``. The servo noise stream skips the rows the settle would have drawn, so every
        tick after the settle draws the same noise as with ``simulate``; the bias and the friction
        of this experiment act from its first tick on."""
        m, d = self.model, self.data
        ticks = int(round(duration / CONTROL_DT))
        key = (self.options, tuple(self.gait.params.values()), ticks)
        state = _SETTLED.get(key)
        if state is None:
            bias, noise, rng = self._bias.copy(), self._noise_std, self._rng
            self._bias[:], self._noise_std = 0.0, 0.0
            self._apply_friction(1.0)
            x0 = d.qpos.copy()
            x0[self.root_qpos : self.root_qpos + 4] = (0.0, 0.0, x0[self.root_qpos + 2], 1.0)
            x0[self.root_qpos + 4 : self.root_qpos + 7] = 0.0
            d.qpos[:] = x0
            d.qvel[:] = 0.0
            mujoco.mj_forward(m, d)
            self._settle(duration)
            state = (d.qpos.copy(), d.qvel.copy(), d.qacc_warmstart.copy(), self._cmd.copy())
            if len(_SETTLED) >= _SETTLED_MAX:
                _SETTLED.pop(next(iter(_SETTLED)))
            _SETTLED[key] = state
            self._bias[:], self._noise_std, self._rng = bias, noise, rng
            self._apply_friction(friction_scale)
            self.stats, self.fallen, self.fault, self._ticks = TrunkStats(), False, "", 0
        qpos, qvel, warm, cmd = state
        x, y, heading = pose
        c, s = math.cos(heading), math.sin(heading)
        r, v = self.root_qpos, self.root_qvel
        d.qpos[:] = qpos
        px, py = qpos[r], qpos[r + 1]
        d.qpos[r : r + 2] = (x + c * px - s * py, y + s * px + c * py)
        mujoco.mju_mulQuat(d.qpos[r + 3 : r + 7], np.array(yaw_quat(heading)), qpos[r + 3 : r + 7].copy())
        d.qvel[:] = qvel
        d.qacc_warmstart[:] = warm
        # the free joint's linear velocity is in the world frame (its angular velocity in the trunk's)
        d.qvel[v : v + 2] = (c * qvel[v] - s * qvel[v + 1], s * qvel[v] + c * qvel[v + 1])
        d.qacc_warmstart[v : v + 2] = (c * warm[v] - s * warm[v + 1], s * warm[v] + c * warm[v + 1])
        self._cmd[:] = cmd
        d.ctrl[:] = cmd + self._bias
        d.time = 0.0
        if self._noise_std > 0.0:  # the rows the settle's ticks would have used
            for _ in range(ticks):
                self._next_noise()
        mujoco.mj_forward(m, d)
        self.refresh()

    def place_ball(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        """Put the ball on the floor at (x, y), rolling without slip at (vx, vy) m/s (at rest by default)."""
        d, r = self.data, self.options.field.ball_radius
        d.qpos[self.ball_qpos : self.ball_qpos + 7] = (x, y, r, 1, 0, 0, 0)
        d.qvel[self.ball_qvel : self.ball_qvel + 6] = (vx, vy, 0.0, -vy / r, vx / r, 0.0)
        mujoco.mj_forward(self.model, d)
        self.refresh()

    def reset_stats(self) -> None:
        """Restart the trunk statistics (the scenario does so at the start of every phase)."""
        self.stats = TrunkStats()

    def _apply_friction(self, scale: float) -> None:
        f = self.model.geom_friction
        f[:] = self._base_friction
        for g in (*self.paw_geoms, self.floor_geom, self.ball_geom):
            f[g, 0] *= scale
        f[self.ball_geom, 2] *= scale
        pf = self.model.pair_friction  # the head–ball pairs: the ball's sliding and rolling friction
        pf[:] = self._base_pair_friction
        pf[:, (0, 1, 3, 4)] *= scale

    # -- commands -----------------------------------------------------------------------------

    def walk(self, vx: float, vy: float, w: float) -> None:
        """Walk with the omnidirectional command (each in [−1, 1]: forward, left, counter-clockwise)."""
        self.gait.command(vx, vy, w)
        self._walking = True

    def stand(self) -> None:
        """Stop stepping and hold the neutral stance."""
        self._walking = False
        self.gait.reset()
        free = ~self._held
        self._desired[:12][free] = self.gait.stance_angles().ravel()[free]

    def set_head(self, tilt1: float, pan: float, tilt2: float) -> None:
        """Head servo targets (rad), clipped to the joint ranges (min(hi, max(lo, x)) as
        conditionals: the same values, without the builtin calls)."""
        (l0, l1, l2), (h0, h1, h2), d = self._head_low, self._head_high, self._desired
        tilt1 = tilt1 if tilt1 > l0 else l0
        pan = pan if pan > l1 else l1
        tilt2 = tilt2 if tilt2 > l2 else l2
        d[12] = tilt1 if tilt1 < h0 else h0
        d[13] = pan if pan < h1 else h1
        d[14] = tilt2 if tilt2 < h2 else h2

    def set_joint_targets(self, targets: dict[str, float]) -> None:
        """Hold the named joints of ``JOINT_NAMES`` at these angles (rad) until ``release_joints``."""
        for name, value in targets.items():
            i = JOINT_NAMES.index(name)
            self._desired[i] = min(self._high[i], max(self._low[i], float(value)))
            if i < 12:
                self._held[i] = True
                self._any_held = True

    def release_joints(self) -> None:
        """Give every leg joint back to the walking engine."""
        self._held[:] = False
        self._any_held = False

    # -- the control tick ---------------------------------------------------------------------

    def tick(self) -> bool:
        """One 8 ms control tick: gait → speed-limited servo targets (+ noise) → the physics steps
        of 8 ms (``substeps``: 4 of 2 ms by default). Returns True when the tick ended the
        experiment's run of the world: ``fault`` or ``fallen`` set.

        Every tick runs this: the numpy calls pass ``out`` positionally (keywords cost more than
        the arithmetic on 15 values), the clamp is one ``clip`` ufunc (the same values as
        minimum then maximum, the bounds being ordered), the noise row is inlined unless a
        subclass draws its own (``_next_noise``)."""
        if self._walking:
            q = self.gait.step(CONTROL_DT)
            if self._any_held:
                np.copyto(self._desired[:12], q, where=~self._held)
            else:
                self._desired[:12] = q
        delta, cmd, ctrl = self._delta, self._cmd, self._ctrl
        _subtract(self._desired, cmd, delta)
        _clip_ufunc(delta, self._min_delta, self._max_delta, delta)
        _add(cmd, delta, cmd)
        _add(cmd, self._bias, ctrl)
        if self._noise_std > 0.0:
            if self._inline_noise:
                row = self._noise_row
                if row >= self._noise_rows:
                    self._draw_noise()
                    row = 0
                self._noise_row = row + 1
                _add(ctrl, self._noise[row], ctrl)
            else:
                _add(ctrl, self._next_noise(), ctrl)
        if self._probe_ball:
            self._probe_steps()
        else:
            _mj_step(self.model, self.data, self.substeps)  # nstep positional: cheaper
        return self._observe()

    def ended(self) -> str | None:
        """How the world ends a phase: ``"fell"`` once the robot fell, else None (the engine asks
        after a tick that returned True, or after every tick while recording)."""
        return "fell" if self.fallen else None

    def _probe_steps(self) -> None:
        """The tick's physics steps one by one, summing the robot's contact forces on the ball."""
        m, d = self.model, self.data
        if self._probe_sensor:
            total, force = self._force_sum, self._sensor_force
            _mj_step(m, d)
            np.copyto(total, force)
            for _ in range(self.substeps - 1):
                _mj_step(m, d)
                _add(total, force, total)
            return
        self._impulse = {}
        for _ in range(self.substeps):
            mujoco.mj_step(m, d)
            self._collect_ball_impulse()

    @property
    def probing_ball(self) -> bool:
        """Whether ``ball_impulse`` is being filled (``probe_ball_contacts``)."""
        return self._probe_ball

    def probe_ball_contacts(self, on: bool = True) -> None:
        """From the next tick on (until ``reset``), sum after each physics step the impulse that every
        robot geom in contact gives the ball (contact force on the ball · timestep, N·s, world
        frame, 3-vector) into ``ball_impulse`` {geom name: impulse}, renewed each tick. A strike
        shorter than a tick (8 ms) is then seen by the geom that gave it, not only by the geoms
        touching at the tick's end. With ``SpeedSettings.probe == "sensor"`` MuJoCo's contact
        sensors compute the forces (they are off while the probe is)."""
        self._probe_ball, self._impulse = on, {}
        if self.speed.probe == "sensor":
            self._force_sum[:] = 0.0
            flags = self.model.opt.disableflags
            bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
            self.model.opt.disableflags = (flags & ~bit) if on else (flags | bit)

    @property
    def ball_impulse(self) -> dict[str, np.ndarray]:
        """{robot geom name: impulse (3,) it gave the ball during the last tick} (``probe_ball_contacts``);
        geoms that did not push the ball are absent."""
        if self.speed.probe != "sensor":
            return self._impulse
        if not self._probe_ball:
            return {}
        total, dt = self._force_sum, self.model.opt.timestep
        return {BALL_CONTACT_GEOMS[i]: total[i] * dt for i in np.flatnonzero(total.any(axis=1))}

    def _collect_ball_impulse(self) -> None:
        m, d, ball = self.model, self.data, self.ball_geom
        dt = m.opt.timestep
        for i in range(int(d.ncon)):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if ball != g1 and ball != g2:
                continue
            other = g2 if g1 == ball else g1
            if not self.robot_geom[other]:
                continue
            mujoco.mj_contactForce(m, d, i, self._force6)
            frame = c.frame.reshape(3, 3)  # rows: normal (geom1 → geom2), tangents
            force = self._force6[:3] @ frame  # on geom2, world frame
            if g1 == ball:
                force = -force
            name = self.geom_names[other]
            j = self._impulse.get(name)
            self._impulse[name] = force * dt if j is None else j + force * dt

    # -- a free ball's roll in the field alone (SpeedSettings.coast) -------------------------------

    def ball_is_free(self) -> bool:
        """True when nothing of the robot can touch the ball any more unless the robot moves a lot:
        no robot contact force on it during the last tick (``ball_impulse``, the probe must be on),
        its center more than ``FREE_DISTANCE`` from the trunk center (farther than any robot geom
        reaches) and moving away, and the trunk nearly still (``STILL_LINEAR``, ``STILL_ANGULAR``)."""
        if not self._probe_ball or self.ball_impulse:
            return False
        b, (rx, ry, _) = self._ball, self._pose
        dx, dy = b[0] - rx, b[1] - ry
        if dx * dx + dy * dy < FREE_DISTANCE * FREE_DISTANCE:
            return False
        q, a, v = self.data.qvel, self.ball_qvel, self.root_qvel
        if q[a] * dx + q[a + 1] * dy <= 0.0:
            return False
        lin = math.sqrt(q[v] ** 2 + q[v + 1] ** 2 + q[v + 2] ** 2)
        ang = math.sqrt(q[v + 3] ** 2 + q[v + 4] ** 2 + q[v + 5] ** 2)
        return lin < STILL_LINEAR and ang < STILL_ANGULAR

    def coast_ball(self, after_tick, max_ticks: int) -> int:
        """Roll the ball on in a model of the field and ball alone (no robot), tick by tick (``substeps``
        steps of the same timestep), until ``after_tick(time, position (3,), velocity (3,))`` returns True
        or ``max_ticks`` ticks have passed; then put the ball's state and the clock into this world
        (the robot keeps the state it had: it is not simulated meanwhile). Every coasted tick's ball
        pose goes to ``coast_track`` (for recordings). Returns the ticks coasted."""
        if self._coast is None:
            bm = compiled_model(self.options, robot=False)
            self._coast = (bm, mujoco.MjData(bm))
            name = lambda n: mujoco.mj_name2id(bm, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
            self._coast_geoms = ((name("floor"), self.floor_geom), (name("ball"), self.ball_geom))
        bm, bd = self._coast
        for gb, gw in self._coast_geoms:  # this experiment's friction scale
            bm.geom_friction[gb] = self.model.geom_friction[gw]
        m, d = self.model, self.data
        qa, va = self.ball_qpos, self.ball_qvel
        mujoco.mj_resetData(bm, bd)
        bd.qpos[:7] = d.qpos[qa : qa + 7]
        bd.qvel[:6] = d.qvel[va : va + 6]
        bd.qacc_warmstart[:6] = d.qacc_warmstart[va : va + 6]
        bd.time = d.time
        qpos, nstep, track = bd.qpos, self.substeps, self.coast_track
        pos, vel = qpos[:3], bd.qvel[:3]
        ticks = 0
        while ticks < max_ticks:
            _mj_step(bm, bd, nstep)
            ticks += 1
            t, q = bd.time, qpos[:7].copy()
            track.append((t, q[:3], q[3:]))
            if after_tick(t, pos, vel):
                break
        d.qpos[qa : qa + 7] = bd.qpos[:7]
        d.qvel[va : va + 6] = bd.qvel[:6]
        d.qacc_warmstart[va : va + 6] = bd.qacc_warmstart[:6]
        d.time = bd.time
        self._impulse = {}
        if self.speed.probe == "sensor":
            self._force_sum[:] = 0.0
        mujoco.mj_forward(m, d)
        self.refresh()
        return ticks

    def _draw_noise(self) -> None:
        self._noise = self._rng.normal(0.0, self._noise_std, size=(256, len(JOINT_NAMES)))
        self._noise_row, self._noise_rows = 0, 256

    def _next_noise(self) -> np.ndarray:
        if self._noise_row >= self._noise_rows:
            self._draw_noise()
        row = self._noise[self._noise_row]
        self._noise_row += 1
        return row

    def refresh(self) -> None:
        """Cache the clock, the trunk pose and ball position as floats (accessors read them many
        times a tick)."""
        self._time = self.data.time
        R = self._trunk_xmat.tolist()
        x, y, self._z = self._trunk_xpos.tolist()
        self._pose = (x, y, h := _atan2(R[3], R[0]))
        self._cos_h, self._sin_h = _cos(h), _sin(h)
        self._ball = self._ball_xpos.tolist()
        self._ball_in_robot = self._goal_heading = None  # computed on first use in this tick

    def _observe(self) -> bool:
        """Refresh the cache; update the trunk statistics, the fall flag and the fault reason
        (``refresh``, ``TrunkStats.add`` and ``_check_divergence`` inlined: this runs every tick).
        Returns ``fault or fallen``."""
        self._time = self.data.time
        R = self._trunk_xmat.tolist()
        x, y, z = self._trunk_xpos.tolist()
        self._z = z
        self._pose = (x, y, h := _atan2(R[3], R[0]))
        self._cos_h, self._sin_h = _cos(h), _sin(h)
        self._ball = self._ball_xpos.tolist()
        self._ball_in_robot = self._goal_heading = None
        roll = _atan2(R[7], R[8])
        r6 = R[6]
        pitch = -_asin(-1.0 if r6 < -1.0 else (1.0 if r6 > 1.0 else r6))
        st = self.stats
        st.n += 1
        st.roll += roll
        st.roll2 += roll * roll
        st.pitch += pitch
        st.pitch2 += pitch * pitch
        if z < st.min_height:
            st.min_height = z
        if z < FALL_HEIGHT or R[8] < FALL_UP_Z:
            self.fallen = True
        self._ticks = ticks = self._ticks + 1
        if self._warnings.tobytes() != self._no_warnings or not ticks % 4:
            self._check_divergence(counted=True)
        return self.fallen or bool(self.fault)

    def _check_divergence(self, counted: bool = False) -> None:
        """MuJoCo flags NaN/inf/huge qpos, qvel, qacc, ctrl (and resets); we also bound |qvel|
        (every 4 ticks). ``counted``: the caller has already counted this tick."""
        if not counted:
            self._ticks += 1
        if self._warnings.tobytes() != self._no_warnings:
            counts = self._warnings
            self.fault = "MuJoCo warning: " + ", ".join(n for n, c in zip(WARNING_NAMES, counts) if c)
            return
        if self._ticks % 4:
            return
        speed = float(_max_reduce(np.abs(self._qvel, self._qvel_abs)))  # ndarray.max/.sum without their Python wrappers
        if not math.isfinite(speed + float(_add_reduce(self._qpos))):
            self.fault = "simulation diverged: NaN/inf in the state"
        elif speed > MAX_SPEED:
            self.fault = f"simulation diverged: |qvel| > {MAX_SPEED}"

    # -- accessors (field frame) --------------------------------------------------------------

    @property
    def time(self) -> float:
        """The clock (s) as of the last tick or ``refresh``."""
        return self._time

    def robot_pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the trunk center; heading = angle of the trunk's x axis from field x."""
        return self._pose

    def ball_position(self) -> np.ndarray:
        """Ball center (3,) in the field frame."""
        return np.array(self._ball)

    def ball_velocity(self) -> np.ndarray:
        """Linear velocity (3,) of the ball in the field frame."""
        a = self.ball_qvel
        return self.data.qvel[a : a + 3].copy()

    def ball_xy(self) -> tuple[float, float]:
        """Ball center (x, y) in the field frame, as floats."""
        b = self._ball
        return b[0], b[1]

    def heading_cos_sin(self) -> tuple[float, float]:
        """(cos, sin) of the robot heading, as ``to_robot`` uses them."""
        return self._cos_h, self._sin_h

    def to_robot(self, x: float, y: float) -> tuple[float, float]:
        """A field point in the robot frame (x forward, y left, origin at the trunk center)."""
        rx, ry, _ = self._pose
        c, s = self._cos_h, self._sin_h
        dx, dy = x - rx, y - ry
        return c * dx + s * dy, -s * dx + c * dy

    def ball_in_robot(self) -> tuple[float, float]:
        """Ball center (x forward, y left) in the robot frame."""
        out = self._ball_in_robot
        if out is None:
            b = self._ball
            rx, ry, _ = self._pose
            c, s = self._cos_h, self._sin_h
            dx, dy = b[0] - rx, b[1] - ry
            out = self._ball_in_robot = (c * dx + s * dy, -s * dx + c * dy)
        return out

    def goal_in_robot(self) -> tuple[float, float]:
        return self.to_robot(*self.goal_center)

    def ready_error(self) -> tuple[float, float]:
        """(x − READY_X, y) of the ball in the robot frame: how far it is from the ready point."""
        bx, by = self.ball_in_robot()
        return bx - READY_X, by

    def ball_ready(self) -> bool:
        """True when the ball sits in the ready window in front of the chin."""
        bx, by = self._ball_in_robot or self.ball_in_robot()
        return abs(bx - READY_X) <= READY_TOL_X and abs(by) <= READY_TOL_Y

    def goal_heading(self) -> float:
        """Direction (rad, field frame) from the ball to the opponent goal center."""
        out = self._goal_heading
        if out is None:
            b = self._ball
            out = self._goal_heading = math.atan2(self.goal_center[1] - b[1], self.goal_center[0] - b[0])
        return out

    def heading_error_to_goal(self) -> float:
        """Goal direction (from the ball) minus the robot heading, wrapped to (−π, π]."""
        a = (self._goal_heading or self.goal_heading()) - self._pose[2]
        return _atan2(_sin(a), _cos(a))

    def ball_speed(self) -> float:
        """|v_xy| of the ball (m/s)."""
        v, a = self._qvel, self.ball_qvel
        return _hypot(float(v[a]), float(v[a + 1]))

    def ball_velocity_xy(self) -> tuple[float, float]:
        """The ball's (v_x, v_y) (m/s, field frame), as floats."""
        v, a = self._qvel, self.ball_qvel
        return float(v[a]), float(v[a + 1])

    def ball_in_goal(self) -> bool:
        """The ball center past the opponent goal line, between the posts (``ballcontrol.in_goal``)."""
        b, (gx, gy, half) = self._ball, self._goal_box
        return b[1] > gy and abs(b[0] - gx) < half

    def head_ball_gap(self, limit: float = 0.3) -> float:
        """The smallest distance (m) between the head's striking geoms (skull, head front) and the
        ball, 0 when they touch, at most ``limit`` (f_BK's closeness for a kick that misses; the
        chin, which holds the ball when a kick starts, does not count)."""
        m, d = self.model, self.data
        return max(0.0, min(mujoco.mj_geomDistance(m, d, g, self.ball_geom, limit, None) for g in self.head_geoms))

    def chin_gap(self) -> float:
        """max(0, |chin tip − ball center| − ball radius) (m), ``ballcontrol.chin_gap``."""
        (c0, c1, c2), (b0, b1, b2) = self._chin_xpos.tolist(), self._ball_xpos.tolist()
        # floats: x ** 2 is libm's pow(x, 2.0) for a float as for numpy's float64 scalar
        dist = _sqrt((c0 - b0) ** 2 + (c1 - b1) ** 2 + (c2 - b2) ** 2)
        return max(0.0, dist - self._ball_radius)

    def chin_position(self) -> np.ndarray:
        """Field position (3,) of the chin tip site."""
        return self.data.site_xpos[self.chin_site].copy()

    def trunk_height(self) -> float:
        return self._z

    def joint_angles(self) -> np.ndarray:
        """Measured angles (15,) in the order of ``JOINT_NAMES``."""
        return self.data.qpos[self.joint_qpos].copy()

    def head_joint_names(self) -> tuple[str, ...]:
        return HEAD_JOINTS
