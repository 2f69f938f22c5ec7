"""Test plugins for the synthetic world whose kicks break the process they run in, for real.

- ``dies_once_kick`` kills its worker process (``os._exit``, as a segfault or an OOM kill would)
  the first time it runs some experiments, and only inside an evaluator's worker, never in the
  test process itself. The experiments it picks die once: a marker file per experiment key (the
  generator's state, shared by the policies of an iteration under common random numbers), created
  atomically in the directory named by ``PGRC_TEST_MARKERS``, says "already died". A retried experiment then gives
  exactly the result of an uninterrupted run.
- ``hanging_kick`` never returns for about one experiment in five (``PGRC_TEST_HANG_RATE``; picked
  by the experiment's own random generator, so the same ones in every evaluator): an infinite loop, as a deadlocked
  controller would. Only a wall-time limit stops it.
"""

import hashlib
import os
import time
from pathlib import Path

from pgrc.hookspecs import hookimpl
from pgrc_plugins.synthetic.scenario import SyntheticBehavior


def _experiment_key(rng) -> str:
    """The experiment's identity: its generator's state when the kick starts (a function of its seed)."""
    return hashlib.sha1(str(rng.bit_generator.state["state"]).encode()).hexdigest()[:16]


class DiesOnceKick(SyntheticBehavior):
    name, role, groups = "dies_once_kick", "kick", ("kick",)

    def start(self, world, params, rng):
        super().start(world, params, rng)
        self.key = _experiment_key(rng)
        self.doomed = rng.uniform() < 0.05  # drawn everywhere, so serial and workers agree

    def quality(self, params):
        markers = os.environ.get("PGRC_TEST_MARKERS")
        if self.doomed and markers and os.environ.get("PGRC_WORKER"):
            # created atomically: under common random numbers two experiments of an iteration share
            # the key, and two workers running them at once must not both die for one marker
            try:
                fd = os.open(Path(markers) / self.key, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return 0.5
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os._exit(3)  # the worker is gone without a word
        return 0.5


class HangingKick(SyntheticBehavior):
    name, role, groups = "hanging_kick", "kick", ("kick",)

    def start(self, world, params, rng):
        super().start(world, params, rng)
        self.hangs = rng.uniform() < float(os.environ.get("PGRC_TEST_HANG_RATE", "0.2"))

    def quality(self, params):
        while self.hangs:
            time.sleep(0.01)
        return 0.5


@hookimpl
def pgrc_register_behaviors(register):
    register(DiesOnceKick)
    register(HangingKick)
