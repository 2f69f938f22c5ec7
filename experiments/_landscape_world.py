"""The landscapes of ``landscapes.py`` as a pgrc world, so that a study can run them through a whole
pgrc run — the learner, its budgets, the race, common random numbers, the final re-evaluation —
and not through an optimizer alone (not a study: ``pgrc-bench --list`` skips files whose name
starts with ``_``).

One parameter group ``x`` of the landscape's 24 normalized coordinates (low 0, high 1, start
0.5), one behavior ``landscape_point`` that reads it, one term ``value``: one experiment is the
landscape's noise-free value at the point plus one draw of its noise from the experiment's
generator (an evaluation of ``repeats=2`` is then the mean of 2 experiments, as
``Landscape.evaluate`` makes it). Register it with ``plugins=[_landscape_world]`` (the study's own
directory on ``sys.path``) and pick a landscape with ``scenario=landscape
scenario.options.landscape=NAME``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from pgrc.hookspecs import hookimpl
from pgrc.options import check_fields, option
from pgrc.params import Parameter, ParameterGroup
from pgrc.world import Behavior, FitnessTerm, GroupParams, Phase, Scenario, Trace, World

from landscapes import K, NOISE, SPECS, make

WORLD = "landscape"
NAMES = [f"x{j:02d}" for j in range(K)]


@lru_cache(maxsize=None)
def landscape(name: str):
    return make(name, *SPECS[name])


def point(params: GroupParams) -> np.ndarray:
    return np.array([params["x"][n] for n in NAMES], float)


class LandscapePoint(Behavior):
    """Reads the 24 coordinates; its phase is one tick, scored by the landscape (``Landscape.measure``)."""

    name = "landscape_point"
    role = "point"
    groups = ("x",)
    world = WORLD
    timeout = 1.0
    doc = "a point of the landscape (reads x)"

    def act(self, world: Any, rng: np.random.Generator) -> None:
        pass


class LandscapeWorld(World):
    def __init__(self, params: GroupParams, rng: np.random.Generator) -> None:
        self.params, self.rng, self.time, self.fault = params, rng, 0.0, ""

    def tick(self) -> bool:
        self.time += 1.0
        return True

    def ended(self) -> str:
        return "done"


@dataclass
class LandscapeOptions:
    landscape: str = option("sep0-near", "the landscape of experiments/landscapes.py", choices=tuple(SPECS))

    def __post_init__(self) -> None:
        check_fields(self, "scenario.options", wording="valid")


class Landscape(Scenario):
    """A landscape of experiments/landscapes.py: one experiment is its value at the point plus one noise draw."""

    name: ClassVar[str] = "landscape"
    world: ClassVar[str] = WORLD
    doc: ClassVar[str] = "the 24-D noisy landscapes of experiments/landscapes.py (studies)"
    Options: ClassVar[type] = LandscapeOptions
    defaults: ClassVar[dict[str, Any]] = {"fitness": {"weights": {"value": 1.0}}}

    def __init__(self, **options: Any) -> None:
        super().__init__(**options)
        self.land = landscape(self.options.landscape)

    def reset(self, params: GroupParams, rng: np.random.Generator) -> LandscapeWorld:
        return LandscapeWorld(params, rng)

    def measure(self, world: LandscapeWorld, behavior: Behavior, phase: Phase, begun: Any) -> dict[str, float]:
        f = float(self.land.true(point(world.params))[0])
        dist, scale = NOISE[self.land.noise]
        n = world.rng.standard_t(2) if dist == "t2" else world.rng.standard_normal()
        return {"true": f, "value": f + scale * float(n)}


class ValueTerm(FitnessTerm):
    """The landscape's noisy value at the point."""

    name = "value"
    role = "point"
    world = WORLD

    def score(self, trace: Trace) -> float:
        p = trace.phase("point")
        return 0.0 if p is None or not p.succeeded else float(p.data["value"])


@hookimpl
def pgrc_register_parameter_groups(register):
    register(ParameterGroup("x", WORLD, tuple(Parameter(n, 0.0, 1.0, 0.5) for n in NAMES)))


@hookimpl
def pgrc_register_behaviors(register):
    register(LandscapePoint)


@hookimpl
def pgrc_register_scenarios(register):
    register(Landscape)


@hookimpl
def pgrc_register_fitness_terms(register):
    register(ValueTerm)
