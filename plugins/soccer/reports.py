"""What a kick of the soccer world must report: ``KickReport``, read by f_BK (the ``kick`` term).

No mujoco import. A soccer kick reports through ``Behavior.measurements(world)``: the mapping it
returns must hold the six required ``KickReport`` keys of ``KickReport.KEYS`` (``kick_head_gap`` is
optional) (``KickReport(...).data()``
makes them). The ``attack_left`` scenario checks that when the kick phase ends, so a kick that
forgets one fails at its first experiment with one line naming the kick and the missing keys
(``PluginError``), not with a ``KeyError`` inside the fitness term. The public kick base
``pgrc_plugins.behaviors.soccer.Kick`` fills the report itself (from ``kick_motion.BallWatch``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

from pgrc.errors import PluginError


@dataclass(frozen=True)
class KickReport:
    """The ball's displacement over one kick, from its start (the kick's ``start``) to its end.

    The kick ends when its ``done`` returns True (for ``Kick``: the motion played, then the ball at
    rest, in the goal, or 3 s after the start) or at its ``timeout``. With b₀ the ball at the start,
    b₁ at the end, u the unit vector from b₀ to the opponent goal center:
    """

    progress: float  # m: (b₁ − b₀)·u, the travel toward the goal (negative: away from it)
    goal_distance: float  # m: |goal center − b₀|, what progress is divided by
    travel: float  # m: |b₁ − b₀|
    angle_error: float  # rad in [0, π]: angle between b₁ − b₀ and u (π if the ball did not move)
    goal: bool  # the ball crossed the goal line between the posts during the kick
    head_strike: bool  # the robot geom that hit the ball hardest is a head geom (neck, skull, head_front, chin)
    head_gap: float = 0.0  # m: the closest the skull or head front came to the ball (0: it touched); optional

    #: fields a kick may leave out of its data, with the value they then take
    OPTIONAL = {"head_gap": 0.0}

    #: Phase.data key of each field (the names the kick phase's data and evaluations.jsonl use).
    KEYS = {
        "progress": "kick_progress",
        "goal_distance": "kick_goal_distance",
        "travel": "kick_travel",
        "angle_error": "kick_angle_error",
        "goal": "goal",
        "head_strike": "head_strike",
        "head_gap": "kick_head_gap",
    }

    def data(self) -> dict[str, Any]:
        """The report as ``Phase.data`` keys (what ``measurements`` returns, or merges into its dict)."""
        return {self.KEYS[f.name]: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_data(cls, data: Mapping[str, Any], behavior: str = "the kick") -> "KickReport":
        """The report in a kick phase's data; ``PluginError`` naming ``behavior`` and every missing
        or non-numeric key."""
        missing = [key for name, key in cls.KEYS.items() if key not in data and name not in cls.OPTIONAL]
        if missing:
            raise PluginError(
                f"kick '{behavior}': its measurements(world) lack {', '.join(missing)} of the soccer world's "
                "KickReport; return KickReport(...).data() merged into them, or subclass "
                "pgrc_plugins.behaviors.soccer.Kick, which reports them (docs/writing-plugins.md)"
            )
        values = {}
        for f in fields(cls):
            key = cls.KEYS[f.name]
            v = data.get(key, cls.OPTIONAL.get(f.name))
            if f.type == "bool":
                if not isinstance(v, (bool, np.bool_, int)):
                    raise PluginError(f"kick '{behavior}': KickReport {key}={v!r} must be a bool")
                values[f.name] = bool(v)
            else:
                try:
                    values[f.name] = float(v)
                except (TypeError, ValueError):
                    raise PluginError(f"kick '{behavior}': KickReport {key}={v!r} must be a number (m or rad)") from None
        return cls(**values)

    @property
    def finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.progress, self.goal_distance, self.travel, self.angle_error))
