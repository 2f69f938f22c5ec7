"""Test plugin: a world of its own written from docs/writing-plugins.md alone ("cart": a cart on a
rail drives to a mark, then brakes; two behaviors, two groups, two terms, one scenario), which
brings its own strategies and weights (``Scenario.defaults``): ``pgrc scenario=cart`` runs it with
nothing else (tests/test_world_defaults.py)."""

from dataclasses import dataclass

from pgrc.hookspecs import hookimpl
from pgrc.options import check_fields, option
from pgrc.params import Parameter, ParameterGroup
from pgrc.world import Behavior, FitnessTerm, Scenario, World

MARK = 1.0  # m: where the cart should stop


class CartWorld(World):
    """A cart on a rail: what the behaviors command (throttle) and what the engine steps (tick)."""

    def __init__(self, friction: float):
        self.time, self.fault = 0.0, ""
        self.x, self.v, self.throttle, self.friction = 0.0, 0.0, 0.0, friction

    def tick(self):  # one 50 ms control tick
        self.time += 0.05
        self.v += (self.throttle - self.friction * self.v) * 0.05
        self.x += self.v * 0.05
        return False  # a tick ends nothing: the behaviors' done() and timeouts do


class Drive(Behavior):
    name, role, world, groups, timeout = "drive", "drive", "cart", ("motor",), 4.0
    doc = "full throttle until the motor's run time has passed"

    def act(self, world, rng):
        world.throttle = self.params["motor"]["power"]

    def done(self, world):
        return world.time >= self.params["motor"]["run_time"]


class Brake(Behavior):
    name, role, world, groups, timeout = "brake", "brake", "cart", ("brakes",), 3.0
    doc = "brake with a force, after a delay"

    def start(self, world, params, rng):
        super().start(world, params, rng)  # keeps self.params
        self.begin = world.time

    def act(self, world, rng):
        on = world.time - self.begin >= self.params["brakes"]["delay"]
        world.throttle = -self.params["brakes"]["force"] * world.v if on else 0.0


@dataclass
class CartOptions:
    friction: float = option(0.5, "rolling friction, 1/s", low=0.0, high=5.0)
    jitter: float = option(0.05, "relative spread of the friction per experiment", low=0.0, high=0.5)

    def __post_init__(self):
        check_fields(self, "scenario.options", wording="valid")


class Cart(Scenario):
    name, world, doc, Options = "cart", "cart", "a cart drives to a mark and stops there", CartOptions
    #: the world's own strategy and weights: `pgrc scenario=cart` needs nothing else
    defaults = {"strategies": {"C1": ["drive", "brake"]}, "fitness": {"weights": {"reach": 1.0, "still": 0.5}}}

    def reset(self, params, rng):
        return CartWorld(self.options.friction * (1.0 + rng.uniform(-1.0, 1.0) * self.options.jitter))

    def measure(self, world, behavior, phase, begun):
        return {"x": world.x, "v": world.v}


class ReachTerm(FitnessTerm):
    name, role, world, doc = "reach", "drive", "cart", "how close to the mark the drive ends"

    def score(self, trace):
        phase = trace.finished("drive")
        return 0.0 if phase is None else max(0.0, 1.0 - abs(phase.data["x"] - MARK))


class StillTerm(FitnessTerm):
    name, role, world, doc = "still", "brake", "cart", "how close to the mark the cart stops, and how still"

    def score(self, trace):
        phase = trace.finished("brake")
        return 0.0 if phase is None else max(0.0, 1.0 - abs(phase.data["x"] - MARK) - abs(phase.data["v"]))


@hookimpl
def pgrc_register_parameter_groups(register):
    register(ParameterGroup("motor", "cart", (Parameter("power", 0.0, 2.0, 0.4), Parameter("run_time", 0.5, 3.0, 1.0))))
    register(ParameterGroup("brakes", "cart", (Parameter("force", 0.0, 10.0, 1.0), Parameter("delay", 0.0, 1.0, 0.5))))


@hookimpl
def pgrc_register_behaviors(register):
    register(Drive)
    register(Brake)


@hookimpl
def pgrc_register_fitness_terms(register):
    register(ReachTerm)
    register(StillTerm)


@hookimpl
def pgrc_register_scenarios(register):
    register(Cart)
