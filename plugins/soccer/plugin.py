"""The soccer world's plugin: the ``attack_left`` scenario and the ``gait`` parameter group.

Imports cheaply (no mujoco): the scenario builds its MuJoCo world on its first experiment.
The behaviors and fitness terms of this world are in ``pgrc_plugins.behaviors.approach`` and
``pgrc_plugins.fitness.approach``, each its own plugin module.
"""

from __future__ import annotations

from pgrc.hookspecs import hookimpl

from .gait import GAIT_GROUP
from .scenario import AttackLeft
from .shifted import AttackLeftShifted


@hookimpl
def pgrc_register_scenarios(register) -> None:
    register(AttackLeft)
    register(AttackLeftShifted)


@hookimpl
def pgrc_register_parameter_groups(register) -> None:
    register(GAIT_GROUP)
