"""pgrc: PG and PG-RC policy-gradient learning of strategies and behavior parameters.

The engine (this package) knows no soccer: worlds, behaviors and fitness terms are plugins
(see ``pgrc.hookspecs``); the built-in ones live in ``plugins/`` (imported as ``pgrc_plugins``).

Here, the contracts a plugin is written against: ``world`` (behaviors, worlds, scenarios, fitness
terms) and ``traces`` (what an experiment yields), ``hookspecs`` and ``plugins`` (the registry),
``params``, ``options``, ``config`` and ``api``; below them, in the order a run goes through them:

    commands/     the command lines: pgrc (run.py, checked by precheck.py), pgrc-resume, ...
    learning/     the layered learner: the plan, sessions, contiguity, exact relevance, the race,
                  the hand-over and the final re-evaluation
    optimizers/   the ask/tell protocol, PG, PG-RC (and its relevance rule), CMA-ES, random search
    evaluation/   one experiment and the episode loop that runs it, and the evaluators that run
                  batches of them
    runs/         what a run writes and reads back: records, journal, resume, sinks, provenance
"""

__version__ = "0.1.0"
