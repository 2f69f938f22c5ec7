"""Registers the soccer world: its scenario, parameter groups, behaviors and fitness terms.

The world's files: the simulation and this plugin in ``pgrc_plugins.soccer``, the behaviors
(B1–B7 and the public ``Kick`` base) in ``pgrc_plugins.behaviors.soccer``, the fitness terms
(f_WG, f_BC, f_BK) in ``pgrc_plugins.fitness.soccer``. One entry point (``soccer``) loads it.

Imports cheaply (no mujoco): the scenario builds its MuJoCo world on its first experiment.
"""

from __future__ import annotations

from pgrc.hookspecs import hookimpl


@hookimpl
def pgrc_register_scenarios(register) -> None:
    from .scenario import AttackLeft
    from .shifted import AttackLeftShifted

    register(AttackLeft)
    register(AttackLeftShifted)


@hookimpl
def pgrc_register_parameter_groups(register) -> None:
    from .gait import GAIT_GROUP
    from .groups_attack import CONTROL_GROUP, KICK_GROUP

    for group in (GAIT_GROUP, CONTROL_GROUP, KICK_GROUP):
        register(group)


@hookimpl
def pgrc_register_behaviors(register) -> None:
    from ..behaviors.soccer.approach import AligningApproach, FastApproach
    from ..behaviors.soccer.control import GradualReach, RotationalCarry
    from ..behaviors.soccer.kicks import HeadSpanningKick, HeadStraightKick, LateralHeadKick

    for cls in (FastApproach, AligningApproach, RotationalCarry, GradualReach,
                HeadStraightKick, HeadSpanningKick, LateralHeadKick):
        register(cls)


@hookimpl
def pgrc_register_fitness_terms(register) -> None:
    from ..fitness.soccer.approach import ApproachTerm
    from ..fitness.soccer.control import ControlTerm
    from ..fitness.soccer.kick import KickTerm

    for term in (ApproachTerm, ControlTerm, KickTerm):
        register(term)
