"""The records a run writes, typed: evaluations, iterations, results — and every experiment's seed.

One definition serves the journal (``evaluations.jsonl``, ``iterations.jsonl``, ``results.json``),
the sinks, ``pgrc-compare``, ``pgrc-replay`` and resuming. Records travel as plain dicts
(``to_dict()``), so sinks and tools written against the JSON keep working.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence

import numpy as np

from pgrc.errors import PgrcError

#: every role an evaluation can have, with its code in the experiment seed (codes are never reused:
#: 5 was a role no evaluation had)
ROLE_CODES = {"policy": 0, "center": 1, "contiguity": 2, "final": 3, "race": 4, "handover": 6, "probe": 7}


def experiment_seed(run_seed: int, layer: int, session: int, iteration: int, role: str, index: int, repeat: int) -> int:
    """The seed of one experiment, from its coordinates only: results do not depend on the
    evaluator, the number of workers, the order experiments finish in, a retry or a resume."""
    ss = np.random.SeedSequence(run_seed, spawn_key=(layer, session, iteration, ROLE_CODES[role], index, repeat))
    return int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))


@dataclass
class EvaluationRecord:
    """One evaluation: the mean fitness of ``repeats`` experiments at one point (one journal line)."""

    index: Optional[int]  # running count of the run's evaluations (None for final re-evaluations)
    layer: int
    session: str  # "L1.0" (layer 1, its session 0), or "final"
    strategies: list[str]
    iteration: int
    role: str  # policy | center | contiguity | race | final | start | handover | probe
    params: dict[str, float]  # raw units
    fitness: float
    terms: dict[str, float]
    experiments: list[dict[str, Any]]  # Outcome.record() each
    status: str  # ok | failed (any experiment failed)
    error: str = ""

    @classmethod
    def from_outcomes(cls, outcomes: Sequence[Any], terms: Iterable[str], **where: Any) -> "EvaluationRecord":
        """The record of the experiments ``outcomes`` (``pgrc.evaluation.experiment.Outcome``) of one point:
        the mean fitness, each term's mean (a missing term counts 0), failed if any experiment
        failed (the first one's error); ``where``: index, layer, session, strategies, iteration,
        role, params. The learner's evaluations and the final re-evaluations both come from here."""
        failed = [o for o in outcomes if o.status != "ok"]
        return cls(fitness=float(np.mean([o.fitness for o in outcomes])),
                   terms={t: float(np.mean([o.terms.get(t) or 0.0 for o in outcomes])) for t in terms},
                   experiments=[o.record() for o in outcomes], status="failed" if failed else "ok",
                   error=failed[0].error if failed else "", **where)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class IterationRecord:
    """One optimizer iteration of one session (one ``iterations.jsonl`` line)."""

    layer: int
    session: str
    strategies: list[str]
    iteration: int
    center: dict[str, float]  # the optimizer's center after the step, raw units, learned parameters
    center_fitness: float
    gradient: Optional[dict[str, float]]  # PG's A_j, if the optimizer has one
    relevance: Optional[dict[str, Optional[float]]]  # PG-RC's R_j
    active: list[str]
    frozen: list[str]
    cluster: list[str]  # contiguity: the sessions whose points this one tried
    adopted: Optional[str]  # contiguity: the session whose point it continues from (None: its own)
    evaluations_used: int
    budget: int
    info: dict[str, float] = field(default_factory=dict)  # optimizer extras (CMA-ES σ, ...)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


RESULTS_KEYS = ("algorithm", "seed", "scenario", "status", "evaluations", "best", "strategies")


def load_results(path: str | Path) -> dict[str, Any]:
    """Read a ``results.json``, or raise ``PgrcError`` with one line saying what is wrong with it."""
    from pgrc.runs.runfiles import read_json

    path = Path(path)
    try:
        data = read_json(path)  # a regular file only, bounded (a FIFO or /dev/zero is refused)
    except FileNotFoundError:
        raise PgrcError(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PgrcError(f"{path}: not valid JSON (truncated or partial run?): {exc}") from None
    if not isinstance(data, dict):
        raise PgrcError(f"{path}: a results.json holds a JSON object, got a {type(data).__name__}")
    missing = [k for k in RESULTS_KEYS if k not in data]
    if missing:
        raise PgrcError(f"{path}: not a pgrc results.json (missing {', '.join(missing)})")
    if not isinstance(data["strategies"], dict):
        raise PgrcError(f"{path}: 'strategies' must be an object")
    return data


#: what two runs of the same config and seed may differ in: wall times, provenance, and the
#: journal digests over them
RUN_VARIANT_KEYS = frozenset({"wall_time", "provenance", "chain", "digest"})


def scrub(obj: Any, drop: Iterable[str] = RUN_VARIANT_KEYS) -> Any:
    """``obj`` (a record, results.json's content) without the keys ``drop``, at every depth: what
    remains must be identical between two runs of one seed (resume, evaluators, workers)."""
    drop = frozenset(drop)
    if isinstance(obj, dict):
        return {k: scrub(v, drop) for k, v in obj.items() if k not in drop}
    if isinstance(obj, list):
        return [scrub(v, drop) for v in obj]
    return obj
