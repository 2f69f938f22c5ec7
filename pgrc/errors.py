"""One base for every error pgrc raises on purpose.

A ``PgrcError`` is a user-facing error: the CLI prints its one-line message and exits non-zero,
without a traceback (``HYDRA_FULL_ERROR=1`` shows it). Each message names the key or plugin,
the bad value and what would be valid.
"""


class PgrcError(Exception):
    """Base of all pgrc errors."""


class ConfigError(PgrcError, ValueError):
    """A bad configuration value: names the key, the value and what is valid."""


class PluginError(PgrcError):
    """A plugin that cannot be registered or found."""


class TooManyFailures(PgrcError):
    """The share of failed experiments passed ``max_failure_rate``."""


def one_line(exc: BaseException) -> str:
    """An exception's message folded into one line (its type's name when it has none)."""
    return " ".join(str(exc).split()) or type(exc).__name__
