"""The hooks a pgrc plugin implements.

Every plugin kind has one ``pgrc_register_*`` hook. The host calls each hook once, with a
``register`` callback; the plugin calls ``register(thing)`` for every thing it provides. The host
keeps the checking and the storage (``pgrc.plugins.Registry``): a duplicate name is refused,
naming both sources. Hooks return nothing; all implementations are called (none stops the others).

A plugin module is listed in the ``pgrc`` entry-point group of its package::

    [project.entry-points.pgrc]
    my_kicks = "my_package.kicks"

and implements hooks with ``@pgrc.hookimpl``. The built-in plugins in ``plugins/`` travel the
same road. Modules named by entry points are imported during discovery: keep heavy imports
(mujoco, rerun) inside functions, not at their top level.
"""

from __future__ import annotations

from typing import Callable

import pluggy

PROJECT = "pgrc"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


# -- the world: what a task is made of -------------------------------------------------------


@hookspec
def pgrc_register_behaviors(register: Callable[[type], None]) -> None:
    """Register behavior classes (subclasses of ``pgrc.world.Behavior``).

    :param register: call ``register(BehaviorClass)`` once per behavior. The class's ``name``
        and ``world`` must be unique together; ``groups`` must name registered parameter groups.
    """


@hookspec
def pgrc_register_parameter_groups(register: Callable[[object], None]) -> None:
    """Register parameter groups (``pgrc.params.ParameterGroup`` instances).

    :param register: call ``register(group)`` once per group; ``(group.world, group.name)``
        must be unique.
    """


@hookspec
def pgrc_register_fitness_terms(register: Callable[[type], None]) -> None:
    """Register fitness terms (subclasses of ``pgrc.world.FitnessTerm``).

    :param register: call ``register(TermClass)`` once per term; ``(world, name)`` unique.
    """


@hookspec
def pgrc_register_scenarios(register: Callable[[type], None]) -> None:
    """Register scenarios (subclasses of ``pgrc.world.Scenario``): a world and a task.

    :param register: call ``register(ScenarioClass)`` once per scenario; ``name`` unique.
    """


@hookspec
def pgrc_register_strategies(register: Callable[[str, list[str]], None]) -> None:
    """Register named strategies: ordered chains of behavior names.

    :param register: call ``register(name, [behavior, ...])``. Strategies in the config's
        ``strategies`` group are registered by the host the same way.
    """


# -- the machinery: how learning runs ----------------------------------------------------------


@hookspec
def pgrc_register_optimizers(register: Callable[[str, type], None]) -> None:
    """Register optimizers with the ask/tell interface of ``pgrc.optimizers.Optimizer``.

    :param register: call ``register(name, OptimizerClass)``; selected by ``algorithm.name``.
    """


@hookspec
def pgrc_register_evaluators(register: Callable[[str, Callable], None]) -> None:
    """Register evaluators: factories ``(spec, registry, **options) -> Evaluator``.

    ``spec`` is the ``pgrc.evaluation.experiment.RunnerSpec`` (scenario name and options, plugin modules) a
    worker needs to build its own world; ``registry`` the run's plugins, for an evaluator that
    runs experiments in this process; ``options`` the ``evaluator.*`` keys (checked against the
    factory's ``Options`` dataclass when it has one). docs/writing-plugins.md, "Evaluators".

    :param register: call ``register(name, factory)``; selected by ``evaluator.name``.
    """


@hookspec
def pgrc_register_sinks(register: Callable[[str, Callable], None]) -> None:
    """Register sinks: factories ``(run_dir, **options) -> pgrc.runs.sinks.Sink``.

    :param register: call ``register(name, factory)``; sinks receive every evaluation and
        iteration (journal files, Rerun, the progress display).
    """
