"""Registers the synthetic world: its groups, seven behaviors, scenario and three terms."""

from pgrc.hookspecs import hookimpl


@hookimpl
def pgrc_register_parameter_groups(register):
    from .model import groups

    for g in groups():
        register(g)


@hookimpl
def pgrc_register_behaviors(register):
    from .scenario import BEHAVIOR_CLASSES

    for cls in BEHAVIOR_CLASSES:
        register(cls)


@hookimpl
def pgrc_register_scenarios(register):
    from .scenario import Synthetic

    register(Synthetic)


@hookimpl
def pgrc_register_fitness_terms(register):
    from .scenario import ApproachTerm, ControlTerm, KickTerm

    for t in (ApproachTerm, ControlTerm, KickTerm):
        register(t)
