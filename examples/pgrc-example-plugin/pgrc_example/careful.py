"""``careful_approach``: a slower, steadier approach for the ``synthetic`` world.

The synthetic world scores each phase with ``behavior.quality(params)`` when it ends (it has no
physics: the engine's loop calls ``act`` once per phase, with nothing to command). This behavior's quality is the same separable quadratic as ``fast_approach``'s, with
its optimum moved by a fixed shift: strategies that use it have their own, nearby optimum, so
contiguity can relate them to the ``fast_approach`` strategies.

Registered through the ``pgrc`` entry-point group (see this package's pyproject.toml), like the
built-in plugins. Only light imports at the top: discovery imports this module.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from pgrc.hookspecs import hookimpl
from pgrc.world import GroupParams
from pgrc_plugins.synthetic import model
from pgrc_plugins.synthetic.scenario import SyntheticBehavior

#: Optimum shift in normalized coordinates, per gait parameter: a slower, lower stride.
SHIFT = {"period": 0.08, "stride": -0.1, "swing_height_front": -0.05, "shoulder_height_front": -0.04}


class CarefulApproach(SyntheticBehavior):
    """Approach the ball with a slower, lower gait (optimum shifted from fast_approach's)."""

    name: ClassVar[str] = "careful_approach"
    role: ClassVar[str] = "approach"
    groups: ClassVar[tuple[str, ...]] = ("gait",)
    doc: ClassVar[str] = "slower, lower-stride approach (example plugin; synthetic world)"

    def quality(self, params: GroupParams) -> float:
        names = [row[0] for row in model.GAIT]
        gait = params["gait"]
        u = np.array([(gait[n] - lo) / (hi - lo) for n, lo, hi, _ in model.GAIT])
        init = np.array([(i - lo) / (hi - lo) for _, lo, hi, i in model.GAIT])
        shift = np.array([SHIFT.get(n, 0.0) for n in names])
        optimum = np.clip(model.optimum("fast_approach", names, init) + shift, 0.05, 0.95)
        return model.quality(u, model.weights("gait", names), optimum)


@hookimpl
def pgrc_register_behaviors(register):
    register(CarefulApproach)


@hookimpl
def pgrc_register_strategies(register):
    # selectable by name: `pgrc strategies=careful` (only it) or `pgrc 'strategies=[paper,careful]'` (added)
    register("careful", ["careful_approach", "gradual_reach", "head_straight_kick"])
