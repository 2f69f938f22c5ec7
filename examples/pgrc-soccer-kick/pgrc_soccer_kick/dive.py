"""``head_dive_kick``: a head kick for the soccer world, with its own ``dive`` parameter group.

From the pose the ball controls leave (ball under the lowered chin), three stages:

1. *crouch* (``crouch`` s): the head keeps the trap, the front legs swing back with the knees
   folded — the chest drops behind the ball;
2. *rear* (``rear`` s): neck up, front legs straight and forward — the chest rears up;
3. *strike*: neck fully down, nose at ``nose``, front legs folded forward to J1 = ``drop`` — the
   chest falls and the head front comes down on the ball's back.

The servos move at their speed limits, so the two times are the kick's speed. ``Kick`` (the
public base) does the rest: it watches the ball, ends the kick when the ball is at rest, in the
goal, or 3 s after the start, and reports the ``KickReport`` that f_BK reads.
"""

from __future__ import annotations

import math

from pgrc.hookspecs import hookimpl
from pgrc.params import Parameter, ParameterGroup
from pgrc_plugins.behaviors.soccer import Kick

D = math.radians

DIVE = ParameterGroup("dive", "soccer", (
    Parameter("crouch", low=0.2, high=0.8, init=0.6, doc="time the crouch is held (s)"),
    Parameter("rear", low=0.2, high=0.8, init=0.5, doc="time the rear-up is held (s)"),
    Parameter("drop", low=D(40), high=D(120), init=D(100), doc="front J1 at the strike (rad): how far the legs fold"),
    Parameter("nose", low=D(-15), high=D(45), init=D(20), doc="head tilt2 at the strike (rad)"),
), doc="head_dive_kick: crouch and rear-up times, leg fold and nose angle at the strike")


class HeadDiveKick(Kick):
    """Crouch behind the ball, rear up, drop the chest and bring the head down on the ball."""

    name = "head_dive_kick"
    groups = ("dive",)
    doc = "crouch, rear up and dive onto the ball with the head (example plugin)"

    def start(self, world, params, rng):
        super().start(world, params, rng)  # keeps self.params, starts the ball's watch, stands
        self.p = params["dive"]
        self.motion_time = self.p["crouch"] + self.p["rear"]

    def move(self, world, t):
        p = self.p
        if t < p["crouch"]:
            head, j1, j3 = (D(-65), 0.0, D(37)), D(-67), D(106)
        elif t < self.motion_time:
            head, j1, j3 = (D(-19), 0.0, D(41)), D(100), D(-17)
        else:
            head, j1, j3 = (D(-75), 0.0, p["nose"]), p["drop"], D(113)
        world.set_head(*head)
        world.set_joint_targets({"FL_J1": j1, "FR_J1": j1, "FL_J3": j3, "FR_J3": j3})


@hookimpl
def pgrc_register_parameter_groups(register):
    register(DIVE)


@hookimpl
def pgrc_register_behaviors(register):
    register(HeadDiveKick)


@hookimpl
def pgrc_register_strategies(register):
    # selectable by name: `pgrc strategies=dive` (only it) or `pgrc 'strategies=[paper,dive]'` (added)
    register("dive", ["fast_approach", "rotational_carry", "head_dive_kick"])
