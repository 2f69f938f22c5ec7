"""Optimizers: the ask/tell protocol (protocol.py) and the optimizers pgrc ships — PG (pg.py), PG-RC
(pg_rc.py, with its relevance rule in relevance.py), CMA-ES (cmaes.py) and random search
(random_search.py). A plugin's optimizer imports the protocol from here:

    from pgrc.optimizers.protocol import Optimizer, Step
"""

from pgrc.optimizers.pg import PG
from pgrc.optimizers.pg_rc import PGRC
from pgrc.optimizers.protocol import (
    BATCH,
    CENTER,
    FOREIGN,
    KINDS,
    Optimizer,
    Step,
    check,
    finite,
    told,
)

__all__ = ["Optimizer", "Step", "check", "finite", "told", "BATCH", "CENTER", "FOREIGN", "KINDS", "PG", "PGRC"]
