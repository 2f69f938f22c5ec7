"""The engine's own plugins: optimizers, evaluators and sinks.

Registered through the ``pgrc`` entry-point group like any third-party plugin.
"""

from __future__ import annotations

from .hookspecs import hookimpl


@hookimpl
def pgrc_register_optimizers(register):
    from .cmaes import CMAES
    from .random_search import RandomSearch
    from .optimizers import PG
    from .pg_rc import PGRC

    register("pg", PG)
    register("pgrc", PGRC)
    register("cmaes", CMAES)
    register("random", RandomSearch)


@hookimpl
def pgrc_register_evaluators(register):
    from .evaluators import ProcessEvaluator, SerialEvaluator
    from .manual import ManualEvaluator
    from .ray_evaluator import RayEvaluator  # imports ray only when built: an optional extra

    register("serial", SerialEvaluator)
    register("process", ProcessEvaluator)
    register("ray", RayEvaluator)
    register("manual", ManualEvaluator)


@hookimpl
def pgrc_register_sinks(register):
    from .journal import JournalSink
    from .plots import PlotSink
    from .progress import ProgressSink

    register("journal", JournalSink)
    register("progress", ProgressSink)
    register("plots", PlotSink)
