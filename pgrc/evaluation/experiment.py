"""One experiment: a behavior chain, a parameter vector, a seed → a scored trace — an experiment in
the paper's sense (§5: one trial), not a protocol preset (``experiment=paper``, conf/experiment/)
nor a study (experiments/, ``pgrc-bench``).

``ExperimentRunner`` is what an evaluator runs, in this process or in a worker. It is built from
a picklable ``RunnerSpec`` (plugin discovery happens again in each worker) and turns every fault
into a failed result: a plugin that raises, a NaN or infinite fitness, a diverging simulation.
"""

from __future__ import annotations

import importlib
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping

import numpy as np

from pgrc.errors import PgrcError
from pgrc.params import split_groups
from pgrc.world import Trace


@dataclass(frozen=True)
class RunnerSpec:
    """Everything a worker needs to rebuild the world: picklable plain data."""

    scenario: str
    scenario_options: dict[str, Any]
    plugins: tuple[str, ...] = ()  # extra plugin modules (importable names)
    failure_penalty: float = 0.0


@dataclass(frozen=True)
class Job:
    """One experiment to run."""

    chain: tuple[str, ...]
    params: dict[str, float]  # qualified name -> raw value
    weights: dict[str, float]  # fitness term -> weight (paper eq. 2)
    seed: int
    record: bool = False


@dataclass
class Outcome:
    """One experiment's result: the ``experiments`` entry of an evaluation, plus its trace."""

    seed: int
    fitness: float
    terms: dict[str, float]
    sim_time: float
    wall_time: float
    status: str  # ok | failed
    error: str = ""
    trace: Trace | None = field(default=None, repr=False)
    retries: int = 0  # times the evaluator re-ran it (a dead worker, a time limit); same seed, same result
    # the job's parameters (qualified names) that no behavior or world code read; None = not known
    # (an evaluator that runs no behavior: a robot, a person). PG-RC freezes what a session never reads.
    unread: tuple[str, ...] | None = None

    def record(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "fitness": self.fitness,
            "terms": self.terms,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "status": self.status,
            "error": self.error,
            "retries": self.retries,
            **({"unread": list(self.unread)} if self.unread is not None else {}),
            # a world's own per-experiment figures (JSON scalars), e.g. {"goal": true, "ball_travel": 1.2}
            "summary": dict(self.trace.data.get("summary", {})) if self.trace is not None else {},
        }


def import_plugins(modules: tuple[str, ...] | list[str]) -> list[object]:
    """Import the ``plugins=[...]`` modules; a module that cannot be imported is a PluginError."""
    from pgrc.errors import PluginError

    imported = []
    for m in modules:
        try:
            imported.append(importlib.import_module(m))
        except ImportError as exc:
            raise PluginError(f"plugins: cannot import plugin module '{m}' ({exc}); "
                              "give an importable module name (is it on PYTHONPATH or installed?)") from None
        except SyntaxError as exc:
            raise PluginError(f"plugins: plugin module '{m}' has a syntax error: {exc.msg} "
                              f"({exc.filename}:{exc.lineno})") from None
        except Exception as exc:  # a plugin that raises at import
            raise PluginError(f"plugins: plugin module '{m}' raised {type(exc).__name__} at import: {exc}") from None
    return imported


class ReadRecorder(Mapping):
    """One parameter group as a behavior gets it: a read-only mapping that notes every key whose
    value is read (``group[name]``, ``get``, ``items()``, ``values()``, ``dict(group)``) into
    ``read``. Asking for the names (``keys()``, ``in``, ``len``) reads no value. A behavior that
    reads its parameters by name reads exactly what it uses; one that copies a whole group reads
    all of it (the safe side: a parameter read is never frozen as unread)."""

    __slots__ = ("_values", "_group", "_read")

    def __init__(self, values: dict[str, float], group: str, read: set[str]) -> None:
        self._values, self._group, self._read = values, group, read

    def __getitem__(self, key: str) -> float:
        value = self._values[key]
        self._read.add(f"{self._group}.{key}")
        return value

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __contains__(self, key: object) -> bool:
        return key in self._values

    def __reduce__(self) -> tuple:  # a copy (pickle, deepcopy) is a plain dict: reads stop being noted
        return dict, (dict(self._values),)


def recorded_groups(values: dict[str, float]) -> tuple[dict[str, ReadRecorder], set[str]]:
    """``split_groups(values)`` with every group a ``ReadRecorder`` into one set of names read."""
    read: set[str] = set()
    return {g: ReadRecorder(v, g, read) for g, v in split_groups(values).items()}, read


class ExperimentRunner:
    """Runs jobs in one process, with the scenario built once."""

    def __init__(self, spec: RunnerSpec, registry: Any | None = None) -> None:
        from pgrc.plugins import load_registry

        self.spec = spec
        self.registry = registry if registry is not None else load_registry(import_plugins(spec.plugins))
        scenario_cls = self.registry.scenario(spec.scenario)
        self.scenario = scenario_cls(**spec.scenario_options)
        self.world = scenario_cls.world

    def time_bound(self, chain: tuple[str, ...]) -> float | None:
        """The scenario's bound on the simulated seconds of one experiment of ``chain`` (None: none)."""
        classes = [self.registry.behavior(name, self.world) for name in chain]
        return self.scenario.sim_time_bound(classes)

    def run(self, job: Job) -> Outcome:
        start = time.perf_counter()
        try:
            chain = [self.registry.behavior(name, self.world)() for name in job.chain]
            params, read = recorded_groups(job.params)
            trace = self.scenario.run(chain, params, np.random.default_rng(job.seed), job.record)
        except PgrcError:  # a plugin that breaks its contract (a kick without its report): stop the run
            raise
        except Exception as exc:  # a behavior or the scenario raised: record it, go on
            return self._failed(job, start, f"{type(exc).__name__}: {exc}", _where(exc))
        if not isinstance(trace, Trace):
            return self._failed(job, start, f"scenario '{self.spec.scenario}' returned {type(trace).__name__}, "
                                            "not a pgrc.world.Trace")
        if trace.status != "ok":
            return self._failed(job, start, trace.error or "scenario reported a failure", trace=trace)
        terms: dict[str, float] = {}
        try:
            for name in job.weights:
                value = self.registry.term(name, self.world)().score(trace)
                bad = _bad_score(value)
                if bad:
                    return self._failed(job, start, f"fitness term '{name}' returned {value!r}: {bad}", trace=trace)
                terms[name] = float(value)
        except Exception as exc:
            return self._failed(job, start, f"fitness term '{name}' raised {type(exc).__name__}: {exc}", trace=trace)
        fitness = sum(job.weights[n] * v for n, v in terms.items())
        if not math.isfinite(fitness):
            bad = [n for n, v in terms.items() if not math.isfinite(v)]
            return self._failed(job, start, f"non-finite fitness from term(s) {bad}", trace=trace, terms=terms)
        unread = tuple(n for n in job.params if n not in read)
        return Outcome(job.seed, fitness, terms, trace.sim_time, time.perf_counter() - start, "ok", "", trace,
                       unread=unread)

    def _failed(
        self, job: Job, start: float, error: str, where: str = "", trace: Trace | None = None,
        terms: dict[str, float] | None = None,
    ) -> Outcome:
        clean = {k: (v if math.isfinite(v) else None) for k, v in (terms or {}).items()}
        return Outcome(
            job.seed, self.spec.failure_penalty, clean, trace.sim_time if trace else 0.0,
            time.perf_counter() - start, "failed", error + (f" ({where})" if where else ""), trace,
        )


def _bad_score(value: Any) -> str:
    """Why a fitness term's value is not a score ("" if it is one): a finite real number in [0, 1]."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        return f"a term must return a number in [0, 1], not {type(value).__name__}"
    if not math.isfinite(float(value)):
        return "a term must return a finite number in [0, 1]"
    if not 0.0 <= float(value) <= 1.0:
        return "a term must return a number in [0, 1]"
    return ""


def _where(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    if not tb:
        return ""
    last = tb[-1]
    return f"at {last.filename.rsplit('/', 1)[-1]}:{last.lineno}"
