"""Test plugin: a world ("handoff") where what the first layer learns on its own term hurts the
last behavior — a walk whose long stride serves the approach term and spoils the shot — so that a
chain's last session does better from the chain's start ⁰X than from the first layer's result:
the case the hand-over (``selection.handover``) is for (tests/test_learner.py)."""

from pgrc.hookspecs import hookimpl
from pgrc.params import Parameter, ParameterGroup
from pgrc.world import Behavior, FitnessTerm, Phase, Scenario, Trace


class Walk(Behavior):
    name, role, world, groups, timeout = "stride_walk", "approach", "handoff", ("legs",), 1.0

    def act(self, world, rng):
        pass


class Shoot(Behavior):
    name, role, world, groups, timeout = "power_shot", "kick", "handoff", ("foot",), 1.0

    def act(self, world, rng):
        pass


class ApproachTerm(FitnessTerm):
    """The approach: best at stride 0.9."""

    name, role, world = "handoff_approach", "approach", "handoff"

    def score(self, trace):
        phase = trace.finished("approach")
        return 0.0 if phase is None else float(phase.data["value"])


class ShotTerm(FitnessTerm):
    """The shot: best at power 0.9, and the shorter the stride before it the better (weight 4)."""

    name, role, world = "handoff_shot", "kick", "handoff"

    def score(self, trace):
        phase = trace.finished("kick")
        return 0.0 if phase is None else float(phase.data["value"])


class Handoff(Scenario):
    name, world = "handoff", "handoff"
    defaults = {"fitness": {"weights": {"handoff_approach": 1.0, "handoff_shot": 4.0}}}

    def run(self, chain, params, rng, record=False):
        stride, power = params["legs"]["stride"], params.get("foot", {}).get("power", 0.3)
        phases, t = [], 0.0
        for b in chain:
            b.start(None, {g: params[g] for g in b.groups}, rng)
            if b.role == "approach":
                value = 1.0 - abs(stride - 0.9)
            else:
                value = (1.0 - stride) * (1.0 - abs(power - 0.9))
            value = min(1.0, max(0.0, value + rng.normal(0.0, 0.01)))
            phases.append(Phase(b.name, b.role, t, t + 1.0, "done", {"value": value}))
            t += 1.0
        return Trace(phases, sim_time=t)


@hookimpl
def pgrc_register_parameter_groups(register):
    register(ParameterGroup("legs", "handoff", (Parameter("stride", 0.0, 1.0, 0.3),)))
    register(ParameterGroup("foot", "handoff", (Parameter("power", 0.0, 1.0, 0.3),)))


@hookimpl
def pgrc_register_behaviors(register):
    register(Walk)
    register(Shoot)


@hookimpl
def pgrc_register_fitness_terms(register):
    register(ApproachTerm)
    register(ShotTerm)


@hookimpl
def pgrc_register_scenarios(register):
    register(Handoff)
