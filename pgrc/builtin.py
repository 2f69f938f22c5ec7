"""The engine's own plugins: optimizers, evaluators and sinks.

Registered through the ``pgrc`` entry-point group like any third-party plugin.
"""

from __future__ import annotations

from pgrc.hookspecs import hookimpl


@hookimpl
def pgrc_register_optimizers(register):
    from pgrc.optimizers.cmaes import CMAES
    from pgrc.optimizers.nevergrad import Nevergrad  # imports nevergrad only when used: an optional extra
    from pgrc.optimizers.optuna import Optuna  # imports optuna only when used: an optional extra
    from pgrc.optimizers.pg import PG
    from pgrc.optimizers.pg_rc import PGRC, PGRCPaper
    from pgrc.optimizers.random_search import RandomSearch

    register("pg", PG)
    register("pgrc", PGRC)
    register("pgrc_paper", PGRCPaper)  # PG-RC with the paper's relevance rule and step
    register("cmaes", CMAES)
    register("random", RandomSearch)
    register("nevergrad", Nevergrad)
    register("optuna", Optuna)


@hookimpl
def pgrc_register_evaluators(register):
    from pgrc.evaluation.evaluators import ProcessEvaluator, SerialEvaluator
    from pgrc.evaluation.manual import ManualEvaluator
    from pgrc.evaluation.ray_evaluator import (
        RayEvaluator,  # imports ray only when built: an optional extra
    )

    register("serial", SerialEvaluator)
    register("process", ProcessEvaluator)
    register("ray", RayEvaluator)
    register("manual", ManualEvaluator)


@hookimpl
def pgrc_register_sinks(register):
    from pgrc.runs.journal import JournalSink
    from pgrc.runs.plots import PlotSink
    from pgrc.runs.progress import ProgressSink

    register("journal", JournalSink)
    register("progress", ProgressSink)
    register("plots", PlotSink)
