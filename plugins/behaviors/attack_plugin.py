"""The soccer world's attack plugin: the control and kick groups, B3–B7, and f_BC, f_BK.

Imports cheaply (no mujoco): the behavior and term modules talk to the world object they get.
"""

from __future__ import annotations

from pgrc.hookspecs import hookimpl


@hookimpl
def pgrc_register_parameter_groups(register) -> None:
    from ..soccer.groups_attack import CONTROL_GROUP, KICK_GROUP

    register(CONTROL_GROUP)
    register(KICK_GROUP)


@hookimpl
def pgrc_register_behaviors(register) -> None:
    from .control import GradualReach, RotationalCarry
    from .kicks import HeadSpanningKick, HeadStraightKick, LateralHeadKick

    for cls in (RotationalCarry, GradualReach, HeadStraightKick, HeadSpanningKick, LateralHeadKick):
        register(cls)


@hookimpl
def pgrc_register_fitness_terms(register) -> None:
    from ..fitness.control import ControlTerm
    from ..fitness.kick import KickTerm

    register(ControlTerm)
    register(KickTerm)
