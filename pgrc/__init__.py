"""pgrc: PG and PG-RC policy-gradient learning of strategies and behavior parameters.

The engine (this package) knows no soccer: worlds, behaviors and fitness terms are plugins
(see ``pgrc.hookspecs``); the built-in ones live in ``plugins/`` (imported as ``pgrc_plugins``).
"""

__version__ = "0.1.0"
