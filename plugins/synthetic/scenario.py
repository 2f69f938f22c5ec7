"""The ``synthetic`` scenario: the paper's task shape with analytic behaviors (see ``model``).

It needs no physics and runs an experiment in microseconds: the tests and the optimizer
benchmarks run on it, and its ground truth (which parameters have no effect, each strategy's
optimum and optimal fitness) goes into ``results.json`` under ``ground_truth``.

It runs on the engine's loop like any world (``pgrc.evaluation.episode``): its world,
``SyntheticWorld``, has a clock and nothing to simulate; a tick advances the clock one simulated
second and ends the phase ``done``, and ``Synthetic.measure`` scores the phase: the behavior's
quality, coupled to the previous phase's, plus Gaussian noise drawn from the experiment's generator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pgrc.options import check_fields, measurement, option
from pgrc.world import Behavior, FitnessTerm, GroupParams, Phase, Scenario, Trace, World

from . import model


class SyntheticBehavior(Behavior):
    """An analytic stand-in: its quality is a quadratic of its group (``model.quality``), scored
    when its phase ends (``Synthetic.measure``). Its phase is one tick of the synthetic world."""

    world = model.WORLD
    timeout = 1.0  # simulated seconds: the one tick of its phase

    def act(self, world: Any, rng: np.random.Generator) -> None:  # nothing to command: the quality is analytic
        pass

    def quality(self, params: GroupParams) -> float:
        group = model.GROUP_OF_ROLE[self.role]
        names, u = _unit(group, params)
        return model.quality(u, model.weights(group, names), model.optimum(self.name, names, _init_unit(group)))


def _rows(group: str) -> list[tuple]:
    return {"gait": model.GAIT, "control": model.CONTROL, "kick": model.KICK}[group]


def _unit(group: str, params: GroupParams) -> tuple[list[str], np.ndarray]:
    rows = _rows(group)
    vals = params[group]
    u = np.array([(vals[n] - lo) / (hi - lo) for n, lo, hi, _ in rows])
    return [r[0] for r in rows], u


def _init_unit(group: str) -> np.ndarray:
    return np.array([(i - lo) / (hi - lo) for _, lo, hi, i in _rows(group)])


def _behavior_class(name: str, role: str, group: str, doc: str) -> type:
    return type(name.title().replace("_", ""), (SyntheticBehavior,),
                {"name": name, "role": role, "groups": (group,), "doc": doc, "__doc__": doc})


BEHAVIOR_CLASSES = [
    _behavior_class(n, role, group, f"synthetic stand-in for the paper's {n} ({role}; reads {group})")
    for n, (role, group, _, _) in model.BEHAVIORS.items()
]


class SyntheticWorld(World):
    """The synthetic world of one experiment: a clock, the experiment's parameters and generator,
    and the previous phase's quality (1 before the first phase). Nothing to simulate: ``tick``
    advances the clock one simulated second and the phase ends there, ``done``."""

    def __init__(self, params: GroupParams, rng: np.random.Generator) -> None:
        self.params, self.rng = params, rng
        self.time = 0.0
        self.fault = ""
        self.previous = 1.0

    def tick(self) -> bool:
        self.time += 1.0
        return True  # it ended the phase

    def ended(self) -> str:
        return "done"


@dataclass
class SyntheticOptions:
    """``synthetic``'s options (``scenario.options.*``)."""

    noise: float = option(0.03, "σ of the Gaussian noise on every term, per experiment; the terms are in [0, 1]",
                          low=0.0, high=1.0)

    def __post_init__(self) -> None:
        check_fields(self, "scenario.options", wording="valid")  # against its bounds (option metadata)


class Synthetic(Scenario):
    """Analytic attacker task: term values from behavior qualities plus Gaussian noise
    (``Options.noise``, the standard deviation of the per-experiment noise on every term)."""

    name: ClassVar[str] = "synthetic"
    world: ClassVar[str] = model.WORLD
    doc: ClassVar[str] = "analytic stand-in of attack_left: no physics, known optimum (tests, benchmarks)"
    Options: ClassVar[type] = SyntheticOptions
    #: as the soccer world's (its stand-in): the paper's strategies, K = 1 per term (paper eq. 2),
    #: the paper's 24th kick parameter
    defaults: ClassVar[dict[str, Any]] = {
        "strategies": "paper",
        "fitness": {"weights": {"approach": 1.0, "control": 1.0, "kick": 1.0}},
        "extra_parameters": {"kick": [{"name": "unused", "low": 0.0, "high": 1.0, "init": 0.5}]},
    }

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self.noise = float(self.options.noise)

    # -- the world's hooks (pgrc.world.Scenario): the engine's loop calls them ------------------

    def reset(self, params: GroupParams, rng: np.random.Generator) -> SyntheticWorld:
        return SyntheticWorld(params, rng)

    def measure(self, world: SyntheticWorld, behavior: Behavior, phase: Phase, begun: Any) -> dict[str, float]:
        """The phase's ``quality`` q (``behavior.quality``) and ``value``: q (an approach) or
        q·(0.5 + 0.5·q_previous), plus N(0, noise²) from the experiment's generator, clipped to [0, 1]."""
        q = behavior.quality(world.params)
        coupled = q if behavior.role == "approach" else q * (0.5 + 0.5 * world.previous)
        value = float(np.clip(coupled + world.rng.normal(0.0, self.noise), 0.0, 1.0))
        world.previous = q
        return {"quality": q, "value": value}

    def ground_truth(self, strategies: dict[str, list[str]], space_names: list[str],
                     weights: dict[str, float]) -> dict[str, Any]:
        """No-effect and weak parameters; each strategy's optimum (no-effect ones at their init)
        and its noise-free optimal fitness: every term is 1 there, so Σ of the weights scored."""
        no_effect = [f"{g}.{n}" for g, names in model.NO_EFFECT.items() for n in sorted(names)]
        weak = [f"{g}.{n}" for g, names in model.WEAK.items() for n in sorted(names)]
        known = {f"{g}.{r[0]}" for g in ("gait", "control", "kick") for r in _rows(g)}
        no_effect += [n for n in space_names if n not in known]  # extra parameters nothing reads
        out = {"no_effect": no_effect, "weak": weak, "strategies": {}}
        for name, chain in strategies.items():
            if any(b not in model.BEHAVIORS for b in chain):
                continue  # a behavior from another plugin: its optimum is not known here
            opt: dict[str, float] = {}
            for b in chain:
                group = model.BEHAVIORS[b][1]
                rows = _rows(group)
                names = [r[0] for r in rows]
                o = model.optimum(b, names, _init_unit(group))
                w = model.weights(group, names)
                for (n, lo, hi, init), oj, wj in zip(rows, o, w):
                    opt[f"{group}.{n}"] = float(lo + oj * (hi - lo)) if wj > 0 else float(init)
            out["strategies"][name] = {"optimum": opt, "fitness": float(sum(weights.values()))}
        return out


class _RoleTerm(FitnessTerm):
    world = model.WORLD
    #: what the term reads: the phase's noisy value (``Synthetic.measure``), as a supervisor gives it
    measurements = {"value": measurement("", "the phase's value, the term's score", low=0, high=1)}

    def score(self, trace: Trace) -> float:
        p = trace.phase(self.role)
        return 0.0 if p is None or not p.succeeded else float(p.data["value"])


class ApproachTerm(_RoleTerm):
    """f_WG: the approach behavior's noisy quality."""

    name = "approach"
    role = "approach"


class ControlTerm(_RoleTerm):
    """f_BC: the control behavior's quality, scaled by the approach's (0.5 + 0.5·q)."""

    name = "control"
    role = "control"


class KickTerm(_RoleTerm):
    """f_BK: the kick's quality, scaled by the control's (0.5 + 0.5·q)."""

    name = "kick"
    role = "kick"
