"""``attack_left_shifted``: the paper's task in a shifted world, the "real robot" of the sim-to-real
check (paper §5, Fig. 7: a start learned in the simulator is learned further on the AIBO).

The same field, robot and behaviors as ``attack_left``, with the physics and the servos changed the
way a real robot differs from its simulation (values in ``SHIFT``):

- the carpet: paw friction 1.0 → 0.8 (the paws slip more), the ball's sliding friction 0.5 → 0.4;
- the ball: 45 → 55 g, rolling friction 0.0025 → 0.0035, contact damping ratio 0.4 → 0.6 (a
  heavier, deader ball that rolls less far);
- the servos: position gains −20 % (legs kp 14 → 11.2, head 8 → 6.4) and damping −20 %;
- a control latency: every servo command reaches the servo 2 control ticks (16 ms) late;
- more noise: servo calibration bias σ 0.01 → 0.02 rad, per-tick servo noise σ 0.005 → 0.01 rad,
  friction spread ±10 → ±15 %, start jitter of robot, heading and ball × 1.5.

Every option of ``attack_left`` is accepted (the shifted noise levels are its defaults here). Importing
this module does not import mujoco.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import TYPE_CHECKING, Any

import numpy as np

from pgrc.errors import ConfigError

from .field import FieldGeometry, SceneOptions
from .robot import RobotGeometry
from .scenario import DEFAULT_OPTIONS, AttackLeft, AttackLeftOptions

if TYPE_CHECKING:
    from .world import SoccerWorld

_R, _F = RobotGeometry(), FieldGeometry()
#: The shift from the nominal world (see the module docstring).
SHIFT: dict[str, float] = {
    "paw_friction": 0.8,
    "ball_slide_friction": 0.4,
    "ball_mass": 0.055,
    "ball_roll_friction": 0.0035,
    "ball_solref_damping": 0.6,
    "servo_gain_scale": 0.8,
    "latency_ticks": 2,
}


@dataclasses.dataclass
class AttackLeftShiftedOptions(AttackLeftOptions):
    """``attack_left``'s options with the shifted world's noise as defaults; the latency rides on
    the per-tick servo noise draw, so ``servo_noise`` must stay > 0."""

    robot_jitter: float = 1.5 * DEFAULT_OPTIONS["robot_jitter"]
    heading_jitter: float = 1.5 * DEFAULT_OPTIONS["heading_jitter"]
    ball_jitter: float = 1.5 * DEFAULT_OPTIONS["ball_jitter"]
    friction_noise: float = 0.15
    servo_bias: float = 0.02
    servo_noise: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.servo_noise > 0:
            raise ConfigError(f"scenario.options.servo_noise={self.servo_noise!r} is invalid; attack_left_shifted "
                              "needs it > 0 (its control latency rides on the per-tick noise), at most 0.1")


#: The shifted world's noise: its option defaults (``attack_left``'s option names).
SHIFTED_OPTIONS: dict[str, float] = {
    k: v for k, v in dataclasses.asdict(AttackLeftShiftedOptions()).items() if v != DEFAULT_OPTIONS[k]
}


def shifted_scene(goal_line: float) -> SceneOptions:
    g = SHIFT["servo_gain_scale"]
    robot = dataclasses.replace(
        _R,
        paw_friction=SHIFT["paw_friction"],
        leg_kp=_R.leg_kp * g,
        leg_kv=_R.leg_kv * g,
        head_kp=_R.head_kp * g,
        head_kv=_R.head_kv * g,
    )
    field = dataclasses.replace(
        _F,
        goal_center=(0.5, float(goal_line)),
        ball_mass=SHIFT["ball_mass"],
        ball_slide_friction=SHIFT["ball_slide_friction"],
        ball_roll_friction=SHIFT["ball_roll_friction"],
        ball_solref_damping=SHIFT["ball_solref_damping"],
    )
    return SceneOptions(robot=robot, field=field)


def _delayed_world_class():
    """SoccerWorld with the servo commands delayed by ``latency_ticks`` (imports mujoco)."""
    from .world import SoccerWorld

    class DelayedSoccerWorld(SoccerWorld):
        """Each tick the servos receive the command of ``latency`` ticks before (plus this tick's
        noise). The command is the nominal world's ``data.ctrl`` (speed-limited target + bias) at
        the moment it adds the tick's noise, so the delay sits between controller and servo."""

        latency = int(SHIFT["latency_ticks"])

        def reset(self, *args: Any, **kwargs: Any) -> None:
            self._sent: deque[np.ndarray] = deque()
            super().reset(*args, **kwargs)

        def _next_noise(self) -> np.ndarray:
            noise = super()._next_noise()
            now = self.data.ctrl.copy()  # this tick's command, before its noise
            if not self._sent:  # just reset: before it, the servos held the previous command
                self._sent.extend(now - self._delta for _ in range(self.latency))
            self._sent.append(now)
            late = self._sent.popleft() if len(self._sent) > self.latency else self._sent[0]
            return late - now + noise  # the tick adds it: ctrl = late command + noise

    return DelayedSoccerWorld


class AttackLeftShifted(AttackLeft):
    """attack_left in a shifted world: carpet, ball, servo gains, latency, noise (paper Fig. 7)."""

    name = "attack_left_shifted"
    world = "soccer"
    doc = "attack_left in a shifted world (friction, ball, servo gains, 16 ms latency, more noise): the 'real robot'"

    Options = AttackLeftShiftedOptions

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self.scene = shifted_scene(self.options.goal_line)

    def world_instance(self) -> "SoccerWorld":
        if self._world is None:
            self._world = _delayed_world_class()(self.scene)
        return self._world
