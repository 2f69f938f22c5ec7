"""Test plugin: a world of its own ("tiny": one behavior, one group, one term, one scenario, a
strategy), to show that a new world inherits none of another world's defaults (tests/test_bad_inputs.py)."""

from dataclasses import dataclass

from pgrc.hookspecs import hookimpl
from pgrc.params import Parameter, ParameterGroup
from pgrc.world import Behavior, FitnessTerm, Phase, Scenario, Trace


class Reach(Behavior):
    name, role, world, groups, timeout = "reach", "reach", "tiny", ("arm",), 1.0

    def act(self, world, rng):
        pass


class ReachTerm(FitnessTerm):
    name, role, world = "reach", "reach", "tiny"

    def score(self, trace):
        phase = trace.finished("reach")
        return 0.0 if phase is None else float(phase.data["closeness"])


@dataclass
class TinyOptions:
    noise: float = 0.01  # the spread of the closeness


class Tiny(Scenario):
    name, world, Options = "tiny", "tiny", TinyOptions

    def run(self, chain, params, rng, record=False):
        phases = []
        for b in chain:
            b.start(None, {g: params[g] for g in b.groups}, rng)
            reach = params["arm"]["reach"]
            closeness = max(0.0, min(1.0, 1.0 - abs(reach - 0.7) + rng.normal(0.0, self.options.noise)))
            phases.append(Phase(b.name, b.role, 0.0, 1.0, "done", {"closeness": closeness}))
        return Trace(phases, sim_time=1.0)


@hookimpl
def pgrc_register_parameter_groups(register):
    register(ParameterGroup("arm", "tiny", (Parameter("reach", 0.0, 1.0, 0.3), Parameter("speed", 0.0, 1.0, 0.5))))


@hookimpl
def pgrc_register_behaviors(register):
    register(Reach)


@hookimpl
def pgrc_register_fitness_terms(register):
    register(ReachTerm)


@hookimpl
def pgrc_register_scenarios(register):
    register(Tiny)


@hookimpl
def pgrc_register_strategies(register):
    register("T1", ["reach"])
