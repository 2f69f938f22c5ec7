"""A test plugin for the synthetic world whose kick kills the worker process it runs in.

It dies only inside a worker (never in the test process itself), and only for some parameters,
so that a run with the process evaluator meets dead workers and must survive them.
"""

import os

from pgrc.hookspecs import hookimpl
from pgrc_plugins.synthetic.scenario import SyntheticBehavior


class SuicidalKick(SyntheticBehavior):
    name, role, groups = "suicidal_kick", "kick", ("kick",)

    def quality(self, params):
        if os.environ.get("PGRC_WORKER") and params["kick"]["k1_tilt1"] > 0.1:  # set in evaluator workers
            os._exit(3)  # a segfault, an OOM kill: the worker is gone without a word
        return 0.5


@hookimpl
def pgrc_register_behaviors(register):
    register(SuicidalKick)
