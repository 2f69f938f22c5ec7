"""The soccer world's behaviors: B1, B2 (``approach``), B3, B4 (``control``), B5–B7 (``kicks``).

A new kick subclasses ``Kick`` (write ``move(world, t)`` and ``motion_time``; the base reports the
``KickReport`` that f_BK reads), or ``KeyframeKick`` to play the ``kick`` group's keyframes its own
way. See docs/writing-plugins.md and docs/soccer-world.md. No mujoco import here.
"""

from ...soccer.reports import KickReport
from .kicks import KeyframeKick, Kick

__all__ = ["Kick", "KeyframeKick", "KickReport"]
