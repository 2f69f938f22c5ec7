"""Test plugin: soccer kicks that break the KickReport contract (tests/test_soccer_attack.py)."""

from pgrc.hookspecs import hookimpl
from pgrc.world import Behavior


class SilentKick(Behavior):
    """Reports nothing: no measurements at all."""

    name, role, groups, world, timeout = "silent_kick", "kick", (), "soccer", 0.2

    def act(self, world, rng):
        pass


class HalfKick(SilentKick):
    """Reports some of the KickReport keys only."""

    name = "half_kick"

    def measurements(self, world):
        return {"kick_travel": 0.0, "goal": False}


@hookimpl
def pgrc_register_behaviors(register):
    register(SilentKick)
    register(HalfKick)
