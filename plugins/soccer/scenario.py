"""``attack_left``: the paper's task in the MuJoCo soccer world.

The robot stands at the origin facing +x, the ball 0.5 m ahead, the opponent goal to its left
(mouth centered at (0.5, 1.5) m in the field frame of ``pgrc_plugins.soccer.field``). Each
experiment draws its own noise from the passed generator: start jitter of robot and ball,
a friction scale, a servo calibration bias per joint and per-tick servo noise, so two repeats
differ and one seed always gives the same trace.

Importing this module does not import mujoco: ``world`` (which does) is imported when the first
experiment builds its world, so plugin discovery stays cheap.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from pgrc.errors import PluginError
from pgrc.options import check_fields, option
from pgrc.world import Behavior, Episode, Fault, Frames, GroupParams, Phase, Scenario, Trace

from .field import FieldGeometry, SceneOptions, scene_xml
from .gait import default_gait
from .reports import KickReport
from .robot import JOINT_NAMES

if TYPE_CHECKING:
    from .world import SoccerWorld

@dataclass
class AttackLeftOptions:
    """``attack_left``'s options (``scenario.options.*``), each refused outside its range."""

    ball_distance: float = option(0.5, "m ahead of the robot; 0.205 puts it under the chin, the field ends at 2.3",
                                  low=0.2, high=2.0)
    robot_jitter: float = option(0.01, "m, σ of the robot's start position (x, y)", low=0.0, high=0.2)
    heading_jitter: float = option(0.03, "rad, σ of the robot's start heading", low=0.0, high=math.pi)
    ball_jitter: float = option(0.02, "m, σ of the ball's start position (x, y)", low=0.0, high=0.2)
    friction_noise: float = option(0.1, "the friction scale is drawn in [1 − a, 1 + a] and must stay > 0", low=0.0,
                                   high=1.0, high_open=True)
    servo_bias: float = option(0.01, "rad, σ of each servo's calibration error, per experiment", low=0.0, high=0.2)
    servo_noise: float = option(0.005, "rad, σ of each servo's target noise per tick", low=0.0, high=0.1)
    settle: float = option(0.2, "s of simulated standing before the first behavior", low=0.0, high=5.0)
    goal_line: float = option(2.5, "m, y of the opponent goal line (mouth centered at x = 0.5; the ball starts at "
                              "y = 0); docs/soccer-world.md, \"Goal distance\"", low=0.5, high=5.0)

    def __post_init__(self) -> None:
        # each field against its bounds (option metadata), worded as pgrc.world.check_option words it
        check_fields(self, "scenario.options", wording="valid")


#: The options' defaults as a dict (for scenarios that derive theirs from attack_left's).
DEFAULT_OPTIONS: dict[str, float] = dataclasses.asdict(AttackLeftOptions())


class AttackLeft(Scenario):
    """Robot at the origin facing +x, ball 0.5 m ahead, opponent goal to the left (paper §5).

    A kick's phase must report a ``KickReport`` (``pgrc_plugins.soccer.reports``): the scenario
    checks it when the kick ends and raises ``PluginError`` naming the kick and the missing keys.
    """

    name = "attack_left"
    world = "soccer"
    doc = "AIBO-like attacker, ball 50 cm ahead, goal to its left (MuJoCo)"
    Options = AttackLeftOptions
    #: what `scenario=attack_left` brings to the run config (pgrc.world.Scenario.defaults): the
    #: paper's five strategies (conf/strategies/paper.yaml), K_WG, K_BC, K_BK of paper eq. 2, and
    #: the paper's 24th kick parameter, which no kick reads
    defaults = {
        "strategies": "paper",
        "fitness": {"weights": {"approach": 1.0, "control": 1.0, "kick": 1.0}},
        "extra_parameters": {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]},
    }
    _records = False  # set once this instance has run a recorded experiment (see recorder)

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self.scene = SceneOptions(field=FieldGeometry(goal_center=(0.5, self.options.goal_line)))
        self._world: "SoccerWorld | None" = None
        self._prefix_cache: OrderedDict[Any, Any] = OrderedDict()  # SpeedSettings.prefix: see _prefix_key

    # -- pickling: the world (MjModel/MjData) is rebuilt in the receiving process --------------

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_world"] = None
        state["_prefix_cache"] = OrderedDict()
        state.pop("_records", None)
        return state

    def world_instance(self) -> "SoccerWorld":
        """This scenario's world, built on first use (the compiled model is cached per process)."""
        if self._world is None:
            from .world import SoccerWorld

            self._world = SoccerWorld(self.scene)
        return self._world

    def scene_xml(self) -> str:
        return scene_xml(self.scene)

    def starts(self) -> dict[str, dict[str, float]]:
        """Named start points for ``start.from=NAME`` (``groups_attack.named_starts``)."""
        from .groups_attack import named_starts

        return named_starts()

    # -- one experiment -----------------------------------------------------------------------

    def reset_world(self, params: GroupParams, rng: np.random.Generator) -> "SoccerWorld":
        """Draw this experiment's noise from ``rng`` and put the world at the start."""
        o = self.options
        world = self.world_instance()
        gait = dict(default_gait())
        gait.update(params.get("gait", {}))
        start = (
            rng.normal(0.0, o.robot_jitter),
            rng.normal(0.0, o.robot_jitter),
            rng.normal(0.0, o.heading_jitter),
        )
        ball = (o.ball_distance + rng.normal(0.0, o.ball_jitter), rng.normal(0.0, o.ball_jitter))
        friction = 1.0 + rng.uniform(-o.friction_noise, o.friction_noise)
        bias = rng.normal(0.0, o.servo_bias, size=len(JOINT_NAMES))
        world.reset(
            gait=gait,
            robot_pose=start,
            ball_xy=ball,
            friction_scale=friction,
            servo_bias=bias,
            servo_noise=o.servo_noise,
            rng=rng,
            settle=o.settle,
        )
        return world

    def check_chain(self, chain: Sequence[type[Behavior]]) -> None:
        """A kick must report its ``KickReport``: one that does not define ``measurements`` is
        refused here, before it runs (one whose report lacks keys, when its phase ends)."""
        for cls in chain:
            if cls.role == "kick" and getattr(cls, "measurements", Behavior.measurements) is Behavior.measurements:
                raise PluginError(
                    f"kick '{cls.name}' reports nothing: a soccer kick's measurements(world) must return the "
                    f"KickReport keys ({', '.join(KickReport.KEYS.values())}); subclass "
                    "pgrc_plugins.behaviors.soccer.Kick, which reports them (docs/writing-plugins.md)"
                )

    def check_parameters(self, space: Any) -> None:
        """A keyframe joint's window (``kick.kN_<joint>``) must lie inside the joint's servo range
        (``robot.JOINT_RANGE_DEG``): the world would clip the rest, so the optimizer would search
        values that all do the same."""
        from .groups_attack import KICK_JOINTS
        from .robot import joint_range

        joints = dict(KICK_JOINTS)
        for name, low, high in zip(space.names, space.low, space.high):
            group, _, short = name.partition(".")
            stage, _, suffix = short.partition("_")
            if group != "kick" or not (stage[:1] == "k" and stage[1:].isdigit()) or suffix not in joints:
                continue
            lo, hi = joint_range(joints[suffix])
            if low < lo - 1e-9 or high > hi + 1e-9:
                raise PluginError(
                    f"parameter {name}: its window [{math.degrees(low):.4g}°, {math.degrees(high):.4g}°] is outside "
                    f"the servo range of {joints[suffix]} [{math.degrees(lo):.4g}°, {math.degrees(hi):.4g}°]; give "
                    "it a window inside the range (docs/soccer-world.md)")

    def check_contract(self, chain: Sequence[type[Behavior]], params: GroupParams) -> None:
        """Each kick of ``chain`` reports its ``KickReport``: one call of its ``measurements``
        right after its ``start`` at the start point, at planning, instead of at its first
        experiment after layers 1–2 ran."""
        rng = np.random.default_rng(0)
        for cls in (c for c in chain if c.role == "kick"):
            world = self.reset_world(params, rng)
            behavior = cls()
            ball_start = world.ball_position().copy()
            behavior.start(world, {g: params[g] for g in cls.groups if g in params}, rng)
            own = behavior.measurements(world)
            if not isinstance(own, Mapping):
                raise PluginError(f"behavior '{cls.name}': measurements(world) returned {type(own).__name__}; "
                                  "it must return a mapping (a dict of JSON scalars and lists)")
            KickReport.from_data({**phase_measurements(world, ball_start, cls.timeout), **own}, cls.name)

    # -- the world's hooks: the engine's loop (pgrc.evaluation.episode) calls them --------------

    def reset(self, params: GroupParams, rng: np.random.Generator) -> "SoccerWorld":
        """The world at the start, its noise drawn from ``rng`` (``reset_world``); a non-finite
        gait parameter is a ``Fault`` (a failed trace)."""
        try:
            return self.reset_world(params, rng)
        except ValueError as exc:  # a non-finite gait parameter
            raise Fault(f"attack_left: {exc}") from None

    def generators(self, rng: np.random.Generator) -> tuple[np.random.Generator, np.random.Generator]:
        """The world's noise and the behaviors' draws from two children of ``rng``, so neither
        shifts the other (and a restored prefix gives the behaviors' generator as it was)."""
        noise_rng, behavior_rng = rng.spawn(2)
        return noise_rng, behavior_rng

    def begin_phase(self, world: "SoccerWorld", behavior: Behavior) -> np.ndarray:
        """Trunk statistics from zero; the ball's position at the phase's start (for ``measure``)."""
        world.reset_stats()
        return world.ball_position()

    def measure(self, world: "SoccerWorld", behavior: Behavior, phase: Phase, begun: np.ndarray) -> dict[str, Any]:
        return phase_measurements(world, begun, behavior.timeout)

    def end_phase(self, world: "SoccerWorld", behavior: Behavior, phase: Phase) -> None:
        """A kick that ran to its end must have reported its ``KickReport`` (one clear line if
        not); a fault drops the world (a diverged world may be corrupt: the next experiment
        rebuilds it)."""
        if behavior.role == "kick" and phase.outcome in ("done", "timeout"):
            KickReport.from_data(phase.data, behavior.name)  # the world's contract: one clear line if broken
        if phase.outcome == "failed":
            self._world = None

    def summarize(self, world: "SoccerWorld", trace: Trace) -> dict[str, Any]:
        return {
            "ball_final": world.ball_position().tolist(),
            "robot_final": list(world.robot_pose()),
            "summary": summary(trace.phases, world.fallen),
        }

    def restore_prefix(self, episode: Episode) -> bool:
        """Under ``SpeedSettings.prefix == "cache"``: the phases before the last restored from a
        snapshot of an earlier experiment with the same key (``_prefix_key``), not simulated. A
        recorded experiment restores only a prefix whose frames were recorded with it."""
        key = self._prefix_key(episode.behaviors, episode.params, episode.rng)
        entry = self._prefix_cache.get(key) if key is not None else None
        cached = entry if entry is not None and (not episode.record or entry[1] is not None) else None
        self._records |= episode.record
        episode.note = (key, cached)
        if cached is None:
            return False
        self._prefix_cache.move_to_end(key)
        world = self.world_instance()
        done_phases, episode.behavior_rng = world.restore(cached[0])
        episode.phases[: len(done_phases)] = done_phases
        episode.first = len(done_phases)
        episode.world = world
        return True

    def recorder(self, episode: Episode) -> "FrameRecorder | None":
        """A ``FrameRecorder`` when recording (resumed from a restored prefix's frames); once this
        scenario has recorded, also for a prefix it will cache, so that it keeps its frames (~1 ms)."""
        key, cached = episode.note
        if cached is not None:
            return FrameRecorder.resume(episode.world, cached[1]) if episode.record else None
        return FrameRecorder(episode.world) if episode.record or (key is not None and self._records) else None

    def keep_prefix(self, episode: Episode) -> None:
        """Cache the world's state before the last behavior (and the prefix's frames, if recorded)."""
        key, _ = episode.note
        if key is None:
            return
        recorder = episode.recorder
        self._keep_prefix(key, episode.world.snapshot(episode.phases[:-1], episode.behavior_rng),
                          recorder.state() if recorder is not None else None)
        if not episode.record:
            episode.recorder = None  # the prefix's frames were for the cache only

    #: prefix snapshots kept per scenario (SpeedSettings.prefix == "cache"): an iteration's seeds
    PREFIX_CACHE_SIZE = 8

    def _prefix_key(self, behaviors: Sequence[Behavior], params: GroupParams, rng: np.random.Generator) -> Any:
        """What the phases before the last depend on: their behaviors, the parameters of the
        groups they (and the world's reset: the gait) read, and the experiment's generator as it
        was made (its seed sequence and state); None when there is nothing to cache."""
        if len(behaviors) < 2 or self.scene.speed.prefix != "cache":
            return None
        groups = sorted({"gait", *(g for b in behaviors[:-1] for g in b.groups)})
        values = tuple((g, tuple(sorted(params.get(g, {}).items()))) for g in groups)
        ss = rng.bit_generator.seed_seq
        seed = (repr(ss.entropy), tuple(ss.spawn_key), ss.n_children_spawned, repr(rng.bit_generator.state))
        return tuple(type(b).__name__ + ":" + b.name for b in behaviors[:-1]), values, seed

    def clear_prefix_cache(self) -> None:
        """Forget every cached prefix (the next experiments simulate theirs); their MjData serve the
        next snapshots, as an evicted entry's do (``SoccerWorld.recycle``)."""
        while self._prefix_cache:
            self._drop_prefix(self._prefix_cache.popitem()[1])

    def _drop_prefix(self, entry: Any) -> None:
        """A cache entry that goes: its snapshot's MjData serves the next snapshot."""
        if entry is not None and self._world is not None:
            self._world.recycle(entry[0])

    def _keep_prefix(self, key: Any, snap: Any, frames: Any = None) -> None:
        """Cache ``snap`` (and the prefix's recorded frames, or None) under ``key``, newest last."""
        self._drop_prefix(self._prefix_cache.pop(key, None))
        self._prefix_cache[key] = (snap, frames)
        while len(self._prefix_cache) > self.PREFIX_CACHE_SIZE:
            self._drop_prefix(self._prefix_cache.popitem(last=False)[1])


def summary(phases: list[Phase], fell: bool) -> dict[str, Any]:
    """JSON scalars for the experiment's record: each phase's outcome and duration, and the fall.

    A behavior may add its own scalars by putting a ``"summary"`` dict in its measurements (the
    kicks do: ``goal``, ``ball_travel``, ``ball_progress``, ``angle_error_deg``, ``peak_speed``).
    """
    out: dict[str, Any] = {"fell": bool(fell), "goal": False}
    for p in phases:
        out[f"{p.role}_outcome"] = p.outcome
        if p.outcome != "skipped":
            out[f"{p.role}_time"] = round(p.end_time - p.start_time, 4)
            out.update(p.data.get("summary", {}))
    return out


def phase_measurements(world: "SoccerWorld", ball_start: np.ndarray, timeout: float) -> dict[str, Any]:
    """What a phase leaves for the fitness terms (all plain floats/lists, JSON-friendly)."""
    roll_std, pitch_std = world.stats.std()
    ex, ey = world.ready_error()
    ball = world.ball_position()
    return {
        "timeout": timeout,
        "ball_in_robot": list(world.ball_in_robot()),
        "ready_error": [ex, ey],
        "ready_distance": math.hypot(ex, ey),
        "heading_error_to_goal": world.heading_error_to_goal(),
        "robot_pose": list(world.robot_pose()),
        "ball": ball.tolist(),
        "ball_moved": float(np.hypot(*(ball[:2] - ball_start[:2]))),
        "roll_std": roll_std,
        "pitch_std": pitch_std,
        "min_trunk_height": world.stats.min_height if world.stats.n else world.trunk_height(),
        "fell": world.fallen,
    }


class FrameRecorder:
    """Every body's pose and the ball's position at every control tick, as ``Frames``."""

    def __init__(self, world: "SoccerWorld") -> None:
        self.world = world
        self.time: list[float] = []
        self.xpos: list[np.ndarray] = []
        self.xquat: list[np.ndarray] = []
        self._coasted = len(world.coast_track)
        self.add()

    def state(self) -> tuple:
        """What ``resume`` needs to go on from here (the arrays are copies already; lists copied)."""
        return list(self.time), list(self.xpos), list(self.xquat), self._coasted

    @classmethod
    def resume(cls, world: "SoccerWorld", state: tuple) -> "FrameRecorder":
        """A recorder that has recorded ``state`` (a restored prefix's frames), on ``world``."""
        rec = cls.__new__(cls)
        rec.world = world
        time_, xpos, xquat, rec._coasted = state
        rec.time, rec.xpos, rec.xquat = list(time_), list(xpos), list(xquat)
        return rec

    def _add_coasted(self) -> None:
        """The ticks the ball coasted alone (``SoccerWorld.coast_ball``): the robot as last recorded."""
        track, ball = self.world.coast_track, self.world.ball_id
        for t, pos, quat in track[self._coasted :]:
            xpos, xquat = self.xpos[-1].copy(), self.xquat[-1].copy()
            xpos[ball], xquat[ball] = pos, quat
            self.time.append(float(t))
            self.xpos.append(xpos)
            self.xquat.append(xquat)
        self._coasted = len(track)

    def add(self) -> None:
        self._add_coasted()
        d = self.world.data
        self.time.append(float(d.time))
        self.xpos.append(d.xpos.copy())
        self.xquat.append(d.xquat.copy())

    def frames(self) -> Frames:
        self._add_coasted()
        xpos = np.array(self.xpos)
        return Frames(
            time=np.array(self.time),
            body_names=list(self.world.body_names),
            xpos=xpos,
            xquat=np.array(self.xquat),
            extra={"ball": xpos[:, self.world.ball_id, :].copy()},
        )
