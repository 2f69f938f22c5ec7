"""The contracts between the engine and a world: behaviors, scenarios, traces, fitness terms.

The engine never looks inside a world. A *scenario* builds the world and runs one experiment: a
chain of *behaviors* (a prefix of a strategy) with one parameter vector and one random generator,
and returns a ``Trace``. *Fitness terms* score a trace; the fitness of an experiment is their
weighted sum (paper eq. 2). All of these are plugins (``pgrc.hookspecs``), and each declares the
``world`` it belongs to, so the same behavior names can exist in several worlds (the MuJoCo
``soccer`` world and the analytic ``synthetic`` one both have ``fast_approach``).

Lifecycle of a behavior inside a stepping world (in the spirit of dm_control's composer): the
scenario calls ``start`` once, then ``act`` every control tick until ``done`` is true or
``timeout`` seconds of simulated time have passed, then ``measurements`` once. Every callback
receives the world object and an explicit ``np.random.Generator``; none may use global randomness.

A scenario's options are a dataclass, ``Scenario.Options``: defaults in one place, absurd values
refused with one line (``check_option``) whether they come from the config or from Python.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from pgrc.errors import ConfigError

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


class Behavior(abc.ABC):
    """A controller for one phase of a task.

    Subclasses set the class attributes and implement ``act``. ``groups`` names the parameter
    groups the behavior reads; ``params`` passed to ``start`` holds exactly those groups.
    """

    name: ClassVar[str]
    role: ClassVar[str]  # "approach" | "control" | "kick" (any string a world uses)
    groups: ClassVar[tuple[str, ...]] = ()
    world: ClassVar[str]
    timeout: ClassVar[float] = 10.0  # simulated seconds before the scenario gives up
    doc: ClassVar[str] = ""

    def start(self, world: Any, params: GroupParams, rng: np.random.Generator) -> None:
        """Called once when the behavior takes over; keep what ``act`` needs on ``self``."""
        self.params = params

    @abc.abstractmethod
    def act(self, world: Any, rng: np.random.Generator) -> None:
        """Called every control tick: set the world's commands (walk command, joint targets)."""

    def done(self, world: Any) -> bool:
        """True when the behavior has reached its goal and hands over to the next one."""
        return False

    def measurements(self, world: Any) -> Mapping[str, Any]:
        """Optional: what this behavior measured during its phase, for the fitness terms.

        A stepping scenario calls it once per phase, when the phase has ended — ``done`` returned
        True, ``timeout`` simulated seconds passed, the robot fell or the simulation faulted — and
        before the next behavior starts. What it returns (JSON scalars and lists, or dicts of them)
        is merged into ``Phase.data`` over the scenario's own measurements of the phase; a
        ``"summary"`` dict in it goes to the experiment's record. A world may require keys for a
        role — the soccer world requires a kick's ``KickReport`` (docs/soccer-world.md) and
        refuses a kick without it at its first experiment. Default: nothing.
        """
        return {}


class Scenario(abc.ABC):
    """A world and a task's initial condition, with its per-experiment noise.

    ``Options`` declares the scenario's config keys (``scenario.options.*``): a ``@dataclass``
    with a default for every field that refuses absurd values in ``__post_init__`` by raising
    ``ConfigError("scenario.options.<key>=<value> is invalid; <what is valid>")``
    (``check_option`` does it for a number). The engine passes the option values as keywords;
    ``__init__`` builds ``self.options = Options(**options)``, so the Python API is checked the
    same way, and an unknown keyword fails naming the valid ones. Without ``Options`` (None) the
    keywords are kept as a dict. A scenario must be picklable or cheap to rebuild: process
    evaluators build one per worker.
    """

    name: ClassVar[str]
    world: ClassVar[str]
    doc: ClassVar[str] = ""
    Options: ClassVar[type | None] = None
    #: the run-config keys the world brings, below the user's: ``{"fitness": {"weights": {TERM: K}},
    #: "extra_parameters": {GROUP: [...]}}`` (paper eq. 2's K; parameters no behavior reads). A run
    #: of another world inherits none of them; a term without a weight weighs 1.
    defaults: ClassVar[Mapping[str, Any]] = {}

    def __init__(self, **options: Any) -> None:
        from pgrc.options import build

        self.options: Any = build("scenario.options", self.Options, options) if self.Options is not None else dict(options)

    @abc.abstractmethod
    def run(
        self,
        chain: Sequence[Behavior],
        params: GroupParams,
        rng: np.random.Generator,
        record: bool = False,
    ) -> Trace:
        """Run one experiment: the behaviors in order, each until done or timed out.

        A behavior that times out or a fall ends the chain: later phases are ``skipped``.
        ``record=True`` fills ``Trace.frames``. Faults (a diverging simulation) return a trace
        with ``status="failed"`` and the reason in ``error``; they do not raise. A behavior that
        breaks the world's contract (a kick without its report) raises ``PluginError``: that is
        a bug to fix, not a fault to survive, and the run stops with that one line.
        """

    def check_chain(self, chain: Sequence[type[Behavior]]) -> None:
        """Refuse, before any experiment, a chain of behavior classes this world cannot score:
        raise ``PluginError`` naming the behavior and what it lacks (the soccer world: a kick
        without ``measurements``). Default: accept every chain."""

    def check_parameters(self, space: Any) -> None:
        """Refuse, at planning, a parameter window this world cannot realize: raise
        ``PluginError`` naming the parameter, its window and the world's limit (the soccer world:
        a keyframe joint's window outside its servo range). ``space`` is the run's
        ``pgrc.params.ParameterSpace`` (``names``, ``low``, ``high`` in raw units). Default:
        accept every window."""

    def check_contract(self, chain: Sequence[type[Behavior]], params: GroupParams) -> None:
        """Check, at planning, with one cheap call and no experiment, what this world requires
        of the behaviors of ``chain`` (classes) at the start point ``params``: raise
        ``PluginError`` naming the behavior and what it broke (the soccer world: a kick's
        ``KickReport``, read from its ``measurements`` right after its ``start``). Default:
        nothing to check."""

    def sim_time_bound(self, chain: Sequence[type[Behavior]]) -> float | None:
        """At most how many simulated seconds one experiment of ``chain`` (behavior classes) runs:
        the ``settle`` option (0 if none) plus every behavior's ``timeout``. Evaluators derive their
        default wall-time limit from it; a scenario that cannot bound its experiments returns None."""
        options = getattr(self, "options", None)
        settle = options.get("settle", 0.0) if isinstance(options, Mapping) else getattr(options, "settle", 0.0)
        return float(settle) + sum(float(getattr(b, "timeout", 0.0)) for b in chain)

    def scene_xml(self) -> str | None:
        """The world's MJCF as simulated, for ``scene.xml`` in the run directory (None: no MJCF)."""
        return None


class FitnessTerm(abc.ABC):
    """Scores one aspect of a trace in [0, 1]; the fitness is the weighted sum (paper eq. 2)."""

    name: ClassVar[str]
    world: ClassVar[str]
    role: ClassVar[str]  # the behavior role it scores; a layer counts the terms of the roles it runs
    doc: ClassVar[str] = ""

    @abc.abstractmethod
    def score(self, trace: Trace) -> float:
        """A value in [0, 1]; 0 when the phase it scores did not run or failed."""


# -- options ------------------------------------------------------------------------------------


def check_option(key: str, value: Any, low: float, high: float, *, high_open: bool = False, what: str = "") -> float:
    """``float(value)`` if it is a real number in [low, high] ([low, high) with ``high_open``),
    else ``ConfigError("<key>=<value> is invalid; valid: a number in [low, high] (<what>)")``.
    (A dataclass field can declare the same bounds as metadata: ``pgrc.options.option``.)"""
    from pgrc.options import Spec

    spec = Spec(meaning=what, low=low, high=high, high_open=high_open)
    if not spec.accepts(value):
        raise ConfigError(f"{key}={value!r} is invalid; {spec.phrase('valid')}{f' ({what})' if what else ''}")
    return float(value)
