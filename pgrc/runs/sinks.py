"""Sinks receive what the learner produces: evaluations, iterations and the final results.

The journal (``evaluations.jsonl``, ``iterations.jsonl``, ``results.json``) is a sink; so are
Rerun and the progress display. A sink that raises is recorded in the log and dropped for the rest
of the run: it never stops learning — unless it is ``required`` (the journal): then the run stops at
once, with status ``failed`` and the sink's error in results.json where it can still be written.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pgrc.errors import PgrcError
from pgrc.world import Scenario, Trace


class SinkError(PgrcError):
    """A required sink failed (e.g. the journal on a full disk): the run stops."""


@dataclass
class RunInfo:
    """What a sink may want to know before the first evaluation."""

    run_dir: Path
    algorithm: str
    seed: int
    scenario: Scenario
    strategies: dict[str, list[str]]  # name -> behavior chain
    layers: list[dict[str, Any]]  # per layer: index, groups, parameters, terms, sessions
    parameters: dict[str, dict[str, float]] = field(default_factory=dict)  # name -> low, high, init
    relevance_threshold: float | None = None


class Sink:
    """Base class: every method is optional."""

    #: a run cannot go on without this sink (the journal): its failure stops the run, status failed
    required = False

    @classmethod
    def from_run(cls, state: Any) -> dict[str, Any]:
        """Keyword options this sink takes from the run's state (``pgrc.runs.resume.RunState``: ``run_dir``,
        ``resume``, ``evaluations`` replayed, ``results_provenance()``) on top of its configured
        ones. A factory that is not a Sink subclass may carry a ``from_run`` attribute too."""
        return {}

    def record_rollouts(self, role: str) -> bool:
        """True if this sink wants the frames of the experiments of evaluations of ``role``
        (``policy``, ``center``, ``contiguity``, ``final``). Recording costs time: say no by default."""
        return False

    def open(self, info: RunInfo) -> None:
        """Called once before the first evaluation."""

    def evaluation(self, record: dict[str, Any], traces: list[Trace]) -> None:
        """One finished evaluation (the ``evaluations.jsonl`` record) and its experiments' traces."""

    def iteration(self, record: dict[str, Any]) -> None:
        """One optimizer iteration (the ``iterations.jsonl`` record)."""

    def message(self, text: str) -> None:
        """A line for the user (a skipped layer, a failure)."""

    def close(self, results: dict[str, Any]) -> None:
        """Called once at the end with the ``results.json`` content."""
