"""The engine's episode loop (``pgrc.evaluation.episode``, ``Scenario.run``): the lifecycle it runs
every world's behaviors through — start, then per tick done? → act → the world's tick → fault? →
ended? until the timeout, then the world's measurements and the behavior's, once — on a toy world
with a clock of 10 ms ticks, and on the synthetic world."""

from __future__ import annotations

import numpy as np
import pytest

from pgrc.errors import PluginError
from pgrc.world import Behavior, Episode, Fault, Frames, Phase, Scenario, World

DT = 0.01


class Line(World):
    """A point on a line: ``push`` sets its speed; a fault at tick ``fault_at``, a fall past ``fall_at``."""

    def __init__(self, fault_at: int | None = None, fall_at: float | None = None, says: bool | None = True) -> None:
        self.time, self.fault, self.x, self.v, self.ticks = 0.0, "", 0.0, 0.0, 0
        self.fault_at, self.fall_at, self.says = fault_at, fall_at, says
        self.log: list[str] = []  # what the engine called, in order

    def push(self, v: float) -> None:
        self.v = v

    def tick(self) -> bool | None:
        self.ticks += 1
        self.time += DT
        self.x += self.v * DT
        self.log.append("tick")
        if self.ticks == self.fault_at:
            self.fault = "diverged"
        return self.says

    def ended(self) -> str | None:
        return "fell" if self.fall_at is not None and self.x > self.fall_at else None


class Walk(Behavior):
    """Moves at ``walk.speed`` until x ≥ ``goal`` (never, with the default goal)."""

    name, role, world, groups, timeout = "walk", "approach", "line", ("walk",), 0.05
    goal = float("inf")

    def start(self, world, params, rng):
        super().start(world, params, rng)
        self.calls = {"start": world.time, "act": 0, "measurements": []}
        world.log.append(f"start {self.name}")

    def act(self, world, rng):
        self.calls["act"] += 1
        world.log.append(f"act {self.name}")
        world.push(self.params["walk"]["speed"])

    def done(self, world):
        return world.x >= self.goal

    def measurements(self, world):
        world.log.append(f"measurements {self.name}")
        self.calls["measurements"].append(world.time)
        return {"x": world.x, "who": "behavior"}


class Reach(Walk):
    name, role, goal, timeout = "reach", "control", 0.02, 1.0


class Kick(Walk):
    name, role, timeout = "kick", "kick", 0.03


class LineScenario(Scenario):
    name, world = "line", "line"

    def __init__(self, **world_options) -> None:
        super().__init__()
        self.world_options = world_options
        self.log: list = []

    def reset(self, params, rng):
        self.log.append("reset")
        self.made = Line(**self.world_options)
        return self.made

    def begin_phase(self, world, behavior):
        world.log.append(f"begin {behavior.name}")
        return world.x

    def measure(self, world, behavior, phase, begun):
        world.log.append(f"measure {behavior.name}")
        return {"moved": world.x - begun, "who": "world", "outcome_seen": phase.outcome}

    def end_phase(self, world, behavior, phase):
        world.log.append(f"end {behavior.name}")

    def summarize(self, world, trace):
        return {"summary": {"x": world.x, "status": trace.status}}


PARAMS = {"walk": {"speed": 1.0}}


def test_a_behavior_that_never_finishes_times_out_and_ends_the_chain():
    sc = LineScenario()
    walk, reach = Walk(), Reach()
    trace = sc.run([walk, reach], PARAMS, np.random.default_rng(0))
    first, second = trace.phases
    assert first.outcome == "timeout" and second.outcome == "skipped"
    assert first.start_time == 0.0 and first.end_time == pytest.approx(Walk.timeout)
    assert walk.calls["act"] == 5 and not hasattr(reach, "calls")  # 5 ticks of 10 ms; reach never started
    assert trace.status == "ok" and trace.sim_time == first.end_time
    assert trace.data["summary"] == {"x": pytest.approx(0.05), "status": "ok"} and trace.data["wall_time"] >= 0.0


def test_done_hands_over_and_the_last_timeout_is_kept():
    trace = LineScenario().run([Reach(), Kick()], PARAMS, np.random.default_rng(0))
    reach, kick = trace.phases
    assert reach.outcome == "done" and reach.end_time == pytest.approx(0.02)  # asked before the third tick
    assert kick.outcome == "timeout" and kick.start_time == reach.end_time
    assert kick.end_time == pytest.approx(0.02 + Kick.timeout) and trace.sim_time == kick.end_time


def test_a_fault_mid_phase_gives_a_failed_trace_it_does_not_raise():
    sc = LineScenario(fault_at=3)
    trace = sc.run([Walk(), Reach()], PARAMS, np.random.default_rng(0))
    assert trace.status == "failed" and trace.error == "walk: diverged"
    assert [p.outcome for p in trace.phases] == ["failed", "skipped"]
    assert trace.phases[0].end_time == pytest.approx(0.03) and sc.made.ticks == 3
    assert trace.phases[0].data["x"] == pytest.approx(0.03)  # measured all the same
    assert trace.data["summary"]["status"] == "failed"


def test_a_tick_that_says_it_ended_nothing_is_not_checked():
    """``tick()`` returning False is the hot path: fault and ended are not read after it."""
    trace = LineScenario(fault_at=1, says=False).run([Walk()], PARAMS, np.random.default_rng(0))
    assert trace.status == "ok" and trace.phases[0].outcome == "timeout"
    trace = LineScenario(fault_at=1, says=None).run([Walk()], PARAMS, np.random.default_rng(0))  # None: check
    assert trace.status == "failed" and trace.phases[0].end_time == pytest.approx(DT)


def test_the_world_ends_a_phase_by_ended():
    trace = LineScenario(fall_at=0.015).run([Walk(), Reach()], PARAMS, np.random.default_rng(0))
    assert [p.outcome for p in trace.phases] == ["fell", "skipped"] and trace.status == "ok"

    class Bogus(Line):
        def ended(self):
            return "exploded"

    sc = LineScenario()
    sc.reset = lambda params, rng: Bogus()
    with pytest.raises(PluginError, match="ended\\(\\) returned 'exploded'"):
        sc.run([Walk()], PARAMS, np.random.default_rng(0))


def test_measurements_are_called_once_per_phase_after_it_ended_and_merged_over_the_worlds():
    sc = LineScenario()
    behaviors = [Reach(), Walk()]
    trace = sc.run(behaviors, PARAMS, np.random.default_rng(0))
    for b, p in zip(behaviors, trace.phases):
        assert b.calls["measurements"] == [p.end_time]  # once, at the phase's end
        assert p.data["who"] == "behavior" and p.data["outcome_seen"] == p.outcome  # measure saw the outcome
        assert list(p.data) == ["moved", "who", "outcome_seen", "x"]  # the world's keys first
    log = sc.made.log
    assert log[:4] == ["begin reach", "start reach", "act reach", "tick"]
    assert log[log.index("measure reach"):log.index("begin walk")] == ["measure reach", "measurements reach", "end reach"]
    assert log.count("measurements walk") == 1 and log[-3:] == ["measure walk", "measurements walk", "end walk"]


def test_contract_breaches_raise_plugin_errors():
    class Careless(Walk):
        def measurements(self, world):
            return [world.x]

    with pytest.raises(PluginError, match="measurements\\(world\\) returned list"):
        LineScenario().run([Careless()], PARAMS, np.random.default_rng(0))

    class NoReset(Scenario):
        name, world = "none", "line"

    with pytest.raises(PluginError, match="neither reset"):
        NoReset().run([Walk()], PARAMS, np.random.default_rng(0))

    class NotAWorld(LineScenario):
        def reset(self, params, rng):
            return object()

    with pytest.raises(PluginError, match="no tick"):
        NotAWorld().run([Walk()], PARAMS, np.random.default_rng(0))


def test_a_fault_at_reset_is_a_failed_trace_with_every_phase_skipped():
    class Unrealizable(LineScenario):
        def reset(self, params, rng):
            raise Fault("line: speed is not finite")

    trace = Unrealizable().run([Walk(), Reach()], PARAMS, np.random.default_rng(0))
    assert trace.status == "failed" and trace.error == "line: speed is not finite"
    assert [p.outcome for p in trace.phases] == ["skipped", "skipped"] and trace.data == {}


class Recorder:
    def __init__(self, world):
        self.world, self.t = world, [world.time]

    def add(self):
        self.t.append(self.world.time)

    def frames(self):
        t = np.array(self.t)
        return Frames(time=t, body_names=["point"], xpos=np.zeros((len(t), 1, 3)), xquat=np.zeros((len(t), 1, 4)))


class Cached(LineScenario):
    """A prefix cache of one entry: the world after every phase but the last, and the generator."""

    def __init__(self, **world_options):
        super().__init__(**world_options)
        self.kept: tuple | None = None

    def recorder(self, episode):
        return Recorder(episode.world) if episode.record else None

    def restore_prefix(self, episode: Episode) -> bool:
        self.log.append("restore_prefix")
        if self.kept is None or len(episode.behaviors) < 2:
            return False
        (x, t, phases, rng_state) = self.kept
        episode.world = self.made = Line()
        episode.world.x, episode.world.time = x, t
        episode.behavior_rng = np.random.default_rng()
        episode.behavior_rng.bit_generator.state = rng_state
        episode.phases[: len(phases)] = [Phase(**vars(p)) for p in phases]
        episode.first = len(phases)
        return True

    def keep_prefix(self, episode: Episode) -> None:
        self.log.append("keep_prefix")
        w = episode.world
        self.kept = (w.x, w.time, [Phase(**vars(p)) for p in episode.phases[:-1]],
                     episode.behavior_rng.bit_generator.state)


def test_a_restored_prefix_runs_only_the_last_phase_and_records_from_there():
    sc = Cached()
    simulated = sc.run([Reach(), Kick()], PARAMS, np.random.default_rng(0), record=True)
    assert sc.log == ["restore_prefix", "reset", "keep_prefix"]
    assert simulated.frames.time[0] == 0.0 and len(simulated.frames.time) == 1 + 2 + 3  # start + every tick
    sc.log.clear()
    reach, kick = Reach(), Kick()
    restored = sc.run([reach, kick], PARAMS, np.random.default_rng(0), record=True)
    assert sc.log == ["restore_prefix"] and not hasattr(reach, "calls")  # no reset, no keep, reach not run
    assert [(p.outcome, p.start_time, p.end_time) for p in restored.phases] == \
        [(p.outcome, p.start_time, p.end_time) for p in simulated.phases]
    assert restored.sim_time == simulated.sim_time and len(restored.frames.time) == 1 + 3
    sc.log.clear()
    sc.run([Kick()], PARAMS, np.random.default_rng(0))  # one behavior: nothing to keep
    assert sc.log == ["restore_prefix", "reset"]


def test_generators_split_the_experiments_generator_between_reset_and_behaviors():
    seen = {}

    class Split(LineScenario):
        def generators(self, rng):
            a, b = rng.spawn(2)
            seen["pair"] = (a, b)
            return a, b

        def reset(self, params, rng):
            seen["reset"] = rng
            return super().reset(params, rng)

    class Drawing(Walk):
        def start(self, world, params, rng):
            super().start(world, params, rng)
            seen["behavior"] = rng

    Split().run([Drawing()], PARAMS, np.random.default_rng(0))
    assert seen["reset"] is seen["pair"][0] and seen["behavior"] is seen["pair"][1]


# -- the synthetic world on the same loop ---------------------------------------------------------


def test_act_is_called_on_the_synthetic_world_and_its_values_are_the_analytic_ones():
    from pgrc.params import ParameterSpace, split_groups
    from pgrc_plugins.synthetic import model
    from pgrc_plugins.synthetic.scenario import BEHAVIOR_CLASSES, Synthetic, SyntheticWorld

    by_name = {c.name: c for c in BEHAVIOR_CLASSES}
    acts: list[tuple[str, object, float]] = []

    def counting(cls):
        class Counting(cls):
            def act(self, world, rng):
                acts.append((self.name, world, world.time))

        return Counting

    chain = [counting(by_name[n]) for n in ("aligning_approach", "gradual_reach", "head_spanning_kick")]
    space = ParameterSpace.from_groups(model.groups())
    params = split_groups(space.as_dict(np.random.default_rng(1).uniform(0, 1, len(space.names))))
    scenario = Synthetic(noise=0.05)
    trace = scenario.run([c() for c in chain], params, np.random.default_rng(7))
    assert [a[0] for a in acts] == ["aligning_approach", "gradual_reach", "head_spanning_kick"]  # once each
    assert all(isinstance(w, SyntheticWorld) for _, w, _ in acts) and [t for *_, t in acts] == [0.0, 1.0, 2.0]
    assert [(p.outcome, p.start_time, p.end_time) for p in trace.phases] == [("done", 0.0, 1.0), ("done", 1.0, 2.0),
                                                                             ("done", 2.0, 3.0)]
    assert trace.sim_time == 3.0 and trace.status == "ok"
    # the values as the analytic model defines them: the same draws from the same generator, in order
    rng, previous = np.random.default_rng(7), 1.0
    for cls, phase in zip(chain, trace.phases):
        q = cls().quality(params)
        coupled = q if cls.role == "approach" else q * (0.5 + 0.5 * previous)
        assert phase.data == {"quality": q, "value": float(np.clip(coupled + rng.normal(0.0, 0.05), 0.0, 1.0))}
        previous = q
