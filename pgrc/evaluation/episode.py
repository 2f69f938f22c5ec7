"""The episode loop: one experiment of a behavior chain in a world, run by the engine.

A world provides its physics and observations — a scenario's hooks (``pgrc.world.Scenario``:
``reset``, ``measure``, ``summarize``, ...) and the ``pgrc.world.World`` object ``reset`` returns
(``time``, ``tick()``, ``fault``, ``ended()``) — and the engine runs the chain's behaviors through
their lifecycle, as dm_control's composer runs a task's hooks:

1. ``check_chain``; one ``Phase`` per behavior (``skipped`` until it runs);
2. ``restore_prefix`` (optional: the phases before the last restored, not simulated), else
   ``generators`` splits the experiment's generator and ``reset`` puts the world at the start
   (a ``Fault`` there is a failed trace); ``recorder`` when recording;
3. for each behavior: (``keep_prefix`` right before the last of two or more) ``begin_phase`` →
   ``start`` → per control tick: ``done``? → ``act`` → ``world.tick()`` → (``recorder.add()``) →
   ``world.fault``? → ``world.ended()``? — until ``timeout`` simulated seconds, then ``done``
   once more; the phase's data: the world's ``measure`` merged under the behavior's
   ``measurements``; ``end_phase``. A phase that did not end ``done`` ends the chain;
4. the trace: ``sim_time`` the world's clock, ``status="failed"`` with ``"<behavior>: <fault>"``
   after a fault, ``data`` the world's ``summarize`` (and ``wall_time``), ``frames`` when recording.

The per-tick loop is the hot path of every simulated experiment: its bound methods are looked up
once per phase, and a tick that says it ended nothing (``tick()`` returned False) skips the checks
unless a recorder runs.
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Sequence

import numpy as np

from pgrc.errors import PluginError
from pgrc.traces import Episode, Fault, GroupParams, Phase, Trace

#: what ``World.ended()`` may end a phase with (a fault is ``World.fault``; ``skipped`` never ran)
ENDED_OUTCOMES = ("done", "timeout", "fell")


def run_episode(
    scenario: Any,  # a pgrc.world.Scenario
    chain: Sequence[Any],  # pgrc.world.Behavior instances or classes
    params: GroupParams,
    rng: np.random.Generator,
    record: bool = False,
) -> Trace:
    """One experiment of ``chain`` (behavior instances, or classes to instantiate) in ``scenario``'s
    world with ``params`` and ``rng``, the loop of this module's docstring; a ``Trace``."""
    wall = time.perf_counter()
    behaviors = [b() if isinstance(b, type) else b for b in chain]
    scenario.check_chain([type(b) for b in behaviors])
    phases = [Phase(behavior=b.name, role=b.role) for b in behaviors]
    episode = Episode(behaviors=behaviors, params=params, rng=rng, record=record, phases=phases)
    try:
        restored = bool(scenario.restore_prefix(episode))
        if not restored:
            reset_rng, episode.behavior_rng = scenario.generators(rng)
            episode.world = scenario.reset(params, reset_rng)
            episode.first = 0
    except Fault as exc:  # this experiment cannot run: a failed trace, every phase skipped
        return Trace(phases=phases, status="failed", error=str(exc))
    world = episode.world
    if not callable(getattr(world, "tick", None)):
        raise PluginError(f"scenario '{type(scenario).__name__}': reset returned {type(world).__name__}, which has "
                          "no tick(); it must return a pgrc.world.World (time, tick(), fault, ended())")
    episode.recorder = scenario.recorder(episode)
    status, error = "ok", ""
    last = len(behaviors) - 1
    for i in range(episode.first, len(behaviors)):
        behavior, phase = behaviors[i], phases[i]
        if i == last and i > 0 and not restored:
            scenario.keep_prefix(episode)
        run_phase(scenario, world, behavior, phase, params, episode.behavior_rng, episode.recorder)
        if phase.outcome == "failed":
            status, error = "failed", f"{behavior.name}: {world.fault}"
        if phase.outcome != "done":
            break
    trace = Trace(phases=phases, sim_time=world.time, status=status, error=error)
    summary = scenario.summarize(world, trace)
    trace.data = {"wall_time": time.perf_counter() - wall, **summary}
    recorder = episode.recorder
    if record and recorder is not None:
        trace.frames = recorder.frames()
    return trace


def run_phase(
    scenario: Any,  # a pgrc.world.Scenario
    world: Any,
    behavior: Any,  # a pgrc.world.Behavior
    phase: Phase,
    params: GroupParams,
    rng: np.random.Generator,
    recorder: Any = None,
) -> None:
    """One behavior's phase: start it, tick until done / timeout / the world ends it / a fault;
    fill ``phase`` (times, outcome, data)."""
    phase.start_time = world.time
    begun = scenario.begin_phase(world, behavior)
    behavior.start(world, {g: params[g] for g in behavior.groups if g in params}, rng)
    end = world.time + behavior.timeout - 1e-9
    outcome = "timeout"
    done, act, tick = behavior.done, behavior.act, world.tick
    add = recorder.add if recorder is not None else None
    while world.time < end:
        if done(world):
            outcome = "done"
            break
        act(world, rng)
        if tick() is False and add is None:  # the tick says it ended nothing (None: it does not say)
            continue
        if add is not None:
            add()
        if world.fault:
            outcome = "failed"
            break
        ended = world.ended()
        if ended is not None:
            if ended not in ENDED_OUTCOMES:
                raise PluginError(f"world {type(world).__name__}: ended() returned {ended!r}; it must return None "
                                  f"or one of {', '.join(ENDED_OUTCOMES)} (a fault is its fault attribute)")
            outcome = ended
            break
    else:
        if done(world):
            outcome = "done"
    phase.end_time = world.time
    phase.outcome = outcome
    data = dict(scenario.measure(world, behavior, phase, begun))
    own = behavior.measurements(world) if hasattr(behavior, "measurements") else {}
    if not isinstance(own, Mapping):
        raise PluginError(f"behavior '{behavior.name}': measurements(world) returned {type(own).__name__}; "
                          "it must return a mapping (a dict of JSON scalars and lists)")
    data.update(own)
    phase.data = data
    scenario.end_phase(world, behavior, phase)
