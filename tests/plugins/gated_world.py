"""Test plugin: a world ("gated") whose second parameter only matters once the first has passed a
gate, and whose third is never read — for PG-RC's exact relevance (tests/test_exact_relevance.py).

closeness = 1 − |a − 0.9| − [a > 0.6]·|b − 0.2|/4 + noise; ``b`` is always read, ``c`` is in the
group but never read. From a = 0.3, b has no effect at all until PG has moved a past 0.6."""

from dataclasses import dataclass

from pgrc.hookspecs import hookimpl
from pgrc.params import Parameter, ParameterGroup
from pgrc.world import Behavior, FitnessTerm, Phase, Scenario, Trace


class Press(Behavior):
    name, role, world, groups, timeout = "press", "press", "gated", ("lever",), 1.0

    def act(self, world, rng):
        pass


class PressTerm(FitnessTerm):
    name, role, world = "press", "press", "gated"

    def score(self, trace):
        phase = trace.finished("press")
        return 0.0 if phase is None else float(phase.data["closeness"])


@dataclass
class GatedOptions:
    noise: float = 0.02  # the spread of the closeness


class Gated(Scenario):
    name, world, Options = "gated", "gated", GatedOptions

    def run(self, chain, params, rng, record=False):
        phases = []
        for b in chain:
            lever = params["lever"]
            a = lever["a"]
            closeness = 1.0 - abs(a - 0.9) - float(a > 0.6) * abs(lever["b"] - 0.2) / 4
            closeness = max(0.0, min(1.0, closeness + rng.normal(0.0, self.options.noise)))
            phases.append(Phase(b.name, b.role, 0.0, 1.0, "done", {"closeness": closeness}))
        return Trace(phases, sim_time=1.0)


@hookimpl
def pgrc_register_parameter_groups(register):
    register(ParameterGroup("lever", "gated", (Parameter("a", 0.0, 1.0, 0.3), Parameter("b", 0.0, 1.0, 0.6),
                                               Parameter("c", 0.0, 1.0, 0.5))))


@hookimpl
def pgrc_register_behaviors(register):
    register(Press)


@hookimpl
def pgrc_register_fitness_terms(register):
    register(PressTerm)


@hookimpl
def pgrc_register_scenarios(register):
    register(Gated)


@hookimpl
def pgrc_register_strategies(register):
    register("G1", ["press"])
