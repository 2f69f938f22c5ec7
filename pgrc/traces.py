"""What an experiment yields and how the engine holds it while it runs: the parameters behaviors
read (``GroupParams``), each behavior's ``Phase``, recorded ``Frames``, the ``Trace`` fitness terms
score, the ``Episode`` the engine's loop runs (``pgrc.evaluation.episode``), and the ``Fault`` that
stops an experiment before it starts. A world is written against them through ``pgrc.world``,
which re-exports them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

#: Parameters as behaviors read them: {group: {parameter short name: value in raw units}}.
GroupParams = Mapping[str, Mapping[str, float]]

#: Outcomes of one behavior inside an experiment.
PHASE_OUTCOMES = ("done", "timeout", "fell", "skipped", "failed")


@dataclass
class Phase:
    """What one behavior of the chain did in one experiment."""

    behavior: str
    role: str
    start_time: float = 0.0  # simulated seconds
    end_time: float = 0.0
    outcome: str = "skipped"  # one of PHASE_OUTCOMES
    data: dict[str, Any] = field(default_factory=dict)  # world-specific measurements

    @property
    def succeeded(self) -> bool:
        return self.outcome == "done"


@dataclass
class Frames:
    """A recorded rollout, for replay and Rerun: every body's pose at every recorded instant."""

    time: np.ndarray  # (T,) simulated seconds
    body_names: list[str]
    xpos: np.ndarray  # (T, nbody, 3) world positions
    xquat: np.ndarray  # (T, nbody, 4) world orientations, (w, x, y, z)
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # e.g. "ball": (T, 3)


@dataclass
class Trace:
    """The result of one experiment, as fitness terms see it."""

    phases: list[Phase]
    sim_time: float = 0.0
    status: str = "ok"  # "ok" | "failed" (a fault, not a poor score)
    error: str = ""
    # world-specific, whole-experiment; data["summary"] (JSON scalars: goal scored, ball travel...)
    # is copied into the experiment's record in evaluations.jsonl and results.json
    data: dict[str, Any] = field(default_factory=dict)
    frames: Frames | None = None  # only when the scenario was asked to record

    def phase(self, role: str) -> Phase | None:
        """The phase of the chain that plays ``role`` (approach, control, kick), if it ran."""
        for p in self.phases:
            if p.role == role:
                return p
        return None

    def finished(self, role: str) -> Phase | None:
        """The phase playing ``role`` if the experiment is ok and that phase ran to its end
        (``done`` or ``timeout``); None if it was skipped, fell or failed — a term scores 0 then."""
        p = self.phase(role)
        return p if self.status == "ok" and p is not None and p.outcome in ("done", "timeout") else None


class Fault(Exception):
    """Raised by a scenario's ``reset`` (or ``restore_prefix``) when this experiment cannot run
    (a parameter the world cannot realize, e.g. a non-finite gait): the engine returns a failed
    ``Trace`` with the message as its ``error``, every phase ``skipped``. A fault *during* a phase
    is the world's ``fault`` attribute instead."""


@dataclass
class Episode:
    """One experiment as the engine runs it (``pgrc.evaluation.episode``); the optional hooks of a
    scenario (``recorder``, ``restore_prefix``, ``keep_prefix``) read and change it."""

    behaviors: list[Any]  # fresh instances, in chain order
    params: GroupParams
    rng: np.random.Generator  # the experiment's generator, as the job made it
    record: bool
    phases: list[Phase]  # one per behavior; restore_prefix fills the restored ones
    world: Any = None  # what reset (or restore_prefix) returned
    behavior_rng: np.random.Generator | None = None  # what the behaviors draw from
    first: int = 0  # the first phase the engine runs (restore_prefix: the number of restored ones)
    recorder: Any = None  # add() after every tick, frames() at the end when record: see Scenario.recorder
    note: Any = None  # the scenario's own, from restore_prefix to recorder and keep_prefix (soccer: its cache key)
