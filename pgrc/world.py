"""The contracts between the engine and a world: behaviors, scenarios, traces, fitness terms.

The engine never looks inside a world. A *scenario* builds the world and sets up one experiment: a
chain of *behaviors* (a prefix of a strategy) with one parameter vector and one random generator,
which gives a ``Trace``. *Fitness terms* score a trace; the fitness of an experiment is their
weighted sum (paper eq. 2). All of these are plugins (``pgrc.hookspecs``), and each declares the
``world`` it belongs to, so the same behavior names can exist in several worlds (the MuJoCo
``soccer`` world and the analytic ``synthetic`` one both have ``fast_approach``).

The engine owns the episode loop (``pgrc.evaluation.episode``, in the spirit of dm_control's
composer, where the environment runs the loop and calls the task's hooks): the scenario's
``reset`` puts a ``World`` (the object behaviors act on: its clock, ``tick``, ``fault``,
``ended``) at the experiment's start; then for each behavior of the chain the engine calls
``start`` once, then every control tick ``done``? → ``act`` → ``world.tick()`` → did the world end
the phase (a fault, a fall, its own end)? until ``timeout`` simulated seconds have passed; then
the scenario's ``measure`` of the phase and the behavior's ``measurements`` once. Every callback
receives the world object and an explicit ``np.random.Generator``; none may use global randomness.

A scenario's options are a dataclass, ``Scenario.Options``: defaults in one place, absurd values
refused with one line (``check_option``) whether they come from the config or from Python.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from pgrc.errors import ConfigError
from pgrc.traces import PHASE_OUTCOMES, Episode, Fault, Frames, GroupParams, Phase, Trace  # noqa: F401 (a world's contracts)


class Behavior(abc.ABC):
    """A controller for one phase of a task.

    Subclasses set the class attributes and implement ``act``. ``groups`` names the parameter
    groups the behavior reads; ``params`` passed to ``start`` holds exactly those groups.
    """

    name: ClassVar[str]
    role: ClassVar[str]  # "approach" | "control" | "kick" (any string a world uses)
    groups: ClassVar[tuple[str, ...]] = ()
    world: ClassVar[str]
    timeout: ClassVar[float] = 10.0  # simulated seconds before the engine ends the phase ("timeout")
    doc: ClassVar[str] = ""

    def start(self, world: Any, params: GroupParams, rng: np.random.Generator) -> None:
        """Called once when the behavior takes over; keep what ``act`` needs on ``self``."""
        self.params = params

    @abc.abstractmethod
    def act(self, world: Any, rng: np.random.Generator) -> None:
        """Called every control tick, before the world's ``tick``: set the world's commands (walk
        command, joint targets)."""

    def done(self, world: Any) -> bool:
        """True when the behavior has reached its goal and hands over to the next one (asked
        before every tick, and once more when ``timeout`` has passed)."""
        return False

    def measurements(self, world: Any) -> Mapping[str, Any]:
        """Optional: what this behavior measured during its phase, for the fitness terms.

        The engine calls it once per phase, when the phase has ended — ``done`` returned True,
        ``timeout`` simulated seconds passed, the world ended the phase (the robot fell) or the
        simulation faulted — and before the next behavior starts. What it returns (JSON scalars and lists, or dicts of them)
        is merged into ``Phase.data`` over the scenario's own measurements of the phase; a
        ``"summary"`` dict in it goes to the experiment's record. A world may require keys for a
        role — the soccer world requires a kick's ``KickReport`` (docs/soccer-world.md) and
        refuses a kick without it at its first experiment. Default: nothing.
        """
        return {}


class World:
    """The object a scenario's ``reset`` returns: what behaviors act on and what the engine steps
    (dm_control's physics). Subclass it, or give your object the same members:

    - ``time``: the clock, in simulated seconds (an attribute or a property), read before every
      tick, at each phase's start and end;
    - ``tick()``: one control tick (the physics steps after a behavior's ``act``). Return False
      when the tick certainly ended nothing (the engine then skips the checks below), True or None
      when it may have;
    - ``fault``: "" while the simulation is sound, else why it cannot go on (diverged physics):
      the phase ends ``failed`` and the trace is failed with this reason;
    - ``ended()``: None while the phase may go on, else the outcome the world ends it with —
      ``"fell"`` (the robot fell: the chain ends), ``"done"`` (the world's own end: the next
      behavior takes over) or ``"timeout"``.
    """

    time: float = 0.0
    fault: str = ""

    def tick(self) -> bool | None:
        raise NotImplementedError(f"{type(self).__name__}.tick(): one control tick of the world")

    def ended(self) -> str | None:
        return None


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

    A world is written as hooks the engine's loop calls (``run``, ``pgrc.evaluation.episode``):
    ``reset`` (required), ``measure``, ``summarize`` and, optional, ``generators``,
    ``begin_phase``, ``end_phase``, ``recorder``, ``restore_prefix``, ``keep_prefix``. A world
    that truly cannot be stepped overrides ``run`` instead.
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

    def run(
        self,
        chain: Sequence[Behavior],
        params: GroupParams,
        rng: np.random.Generator,
        record: bool = False,
    ) -> Trace:
        """Run one experiment: the behaviors in order, each until done or timed out — the engine's
        loop (``pgrc.evaluation.episode.run_episode``), which calls this scenario's hooks.

        A phase that does not end ``done`` (timeout, fall, fault) ends the chain: later phases are
        ``skipped``. ``record=True`` fills ``Trace.frames``. Faults (a diverging simulation) return
        a trace with ``status="failed"`` and the reason in ``error``; they do not raise. A behavior
        that breaks the world's contract (a kick without its report) raises ``PluginError``: that
        is a bug to fix, not a fault to survive, and the run stops with that one line. A world
        that cannot be stepped (a robot behind a person, a closed simulator) overrides ``run``
        and keeps this contract itself.
        """
        from pgrc.evaluation.episode import run_episode

        return run_episode(self, chain, params, rng, record)

    # -- the world's hooks, called by the engine's loop ------------------------------------------

    def reset(self, params: GroupParams, rng: np.random.Generator) -> World:
        """Required (unless ``run`` is overridden): draw this experiment's noise from ``rng`` and
        return the world at the experiment's start (a ``World``: ``time``, ``tick()``, ``fault``,
        ``ended()``). ``params`` is ``{group: {name: value}}`` of the whole chain, raw units. Raise
        ``Fault(reason)`` for an experiment that cannot run (a failed trace, not an exception)."""
        from pgrc.errors import PluginError

        raise PluginError(f"scenario '{type(self).__name__}' implements neither reset(params, rng), which the "
                          "engine's loop calls, nor run(chain, params, rng, record); see docs/writing-plugins.md")

    def generators(self, rng: np.random.Generator) -> tuple[np.random.Generator, np.random.Generator]:
        """Optional: the experiment's generator split into ``reset``'s and the behaviors' (default:
        the same generator for both; the soccer world spawns two children, so the world's noise
        and the behaviors' draws never shift each other)."""
        return rng, rng

    def begin_phase(self, world: Any, behavior: Behavior) -> Any:
        """Optional: called at a phase's start, before the behavior's ``start``; what it returns is
        given to ``measure`` (the soccer world resets its trunk statistics and returns where the
        ball was). Default: None."""
        return None

    def measure(self, world: Any, behavior: Behavior, phase: Phase, begun: Any) -> Mapping[str, Any]:
        """Optional: the world's measurements of a phase that has ended (``phase`` has its times
        and outcome; ``begun`` is what ``begin_phase`` returned): JSON scalars and lists for
        ``Phase.data``, under the behavior's own ``measurements``. Default: nothing."""
        return {}

    def end_phase(self, world: Any, behavior: Behavior, phase: Phase) -> None:
        """Optional: called once a phase's data is complete (the world's measurements, then the
        behavior's): check what the world requires of it (raise ``PluginError``: the soccer world's
        ``KickReport``), react to how it ended (the soccer world rebuilds its world after a fault)."""

    def summarize(self, world: Any, trace: Trace) -> Mapping[str, Any]:
        """Optional: the experiment's ``Trace.data`` (world-specific, whole-experiment), from the
        world at the end and the trace (its phases and status): a ``"summary"`` dict of JSON
        scalars there is copied into the experiment's record. The engine adds ``wall_time``.
        Default: nothing."""
        return {}

    def recorder(self, episode: Episode) -> Any:
        """Optional: what records the rollout when ``episode.record`` (a ``record=True`` experiment),
        or None: an object with ``add()``, called after every tick (before the fault and end checks),
        and ``frames() -> Frames``, called once at the end for ``Trace.frames``. Called once the
        world is reset or restored. Default: None (the trace has no frames)."""
        return None

    def restore_prefix(self, episode: Episode) -> bool:
        """Optional: put the world in the state after the chain's first behaviors instead of
        simulating them (the soccer world's prefix cache under common random numbers). Called
        first in every experiment; return True after setting ``episode.world``,
        ``episode.behavior_rng``, the restored ``episode.phases[:k]`` and ``episode.first = k``;
        False to have the engine ``reset`` the world. ``episode.note`` is yours. Default: False."""
        return False

    def keep_prefix(self, episode: Episode) -> None:
        """Optional: called once per experiment whose prefix was simulated, right before the last
        behavior of a chain of two or more starts: keep what ``restore_prefix`` needs (the world's
        state, ``episode.phases[:-1]``, ``episode.behavior_rng``); may set ``episode.recorder`` to
        None (frames recorded for the cache only)."""

    # -- checks before experiments ---------------------------------------------------------------

    def check_chain(self, chain: Sequence[type[Behavior]]) -> None:
        """Refuse, before any experiment, a chain of behavior classes this world cannot score:
        raise ``PluginError`` naming the behavior and what it lacks (the soccer world: a kick
        without ``measurements``). The engine's loop also calls it before every experiment.
        Default: accept every chain."""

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
    #: the keys of its phase's data it reads, each with its unit and valid values
    #: (``pgrc.options.measurement``): answers scored outside the simulator (``evaluator=manual``)
    #: are checked against them, and pgrc-ask lists them; a key it reads but does not declare
    #: takes any finite number or true/false
    measurements: ClassVar[Mapping[str, Any]] = {}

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
