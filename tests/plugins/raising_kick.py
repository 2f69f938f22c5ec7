"""A test plugin for the synthetic world: ``raising_kick`` raises in every experiment (a broken
behavior), so a strategy ending with it runs none of its kick experiments."""

from pgrc.hookspecs import hookimpl
from pgrc_plugins.synthetic.scenario import SyntheticBehavior


class RaisingKick(SyntheticBehavior):
    name, role, groups = "raising_kick", "kick", ("kick",)

    def quality(self, params):
        raise RuntimeError("servo overload")


@hookimpl
def pgrc_register_behaviors(register):
    register(RaisingKick)
