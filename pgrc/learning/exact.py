"""What has no effect, exactly: PG-RC's relevance where it can be known rather than estimated.

Gradients cannot tell, within a session at the paper's protocol, a weak parameter from one with
no effect (docs/algorithm.md, "Relevance: pgrc's rule"). Two things can be known exactly, and
``pgrc.learning.learner`` tells them to an optimizer whose ``exact_relevance`` asks for them:

- **unread**: every experiment reports the parameters no behavior (and no world code) read
  (``pgrc.evaluation.experiment.ReadRecorder``). A parameter that no experiment of the session read, while
  other parameters of its group were read, has no effect: it is excluded from the start on, and
  included again the first time an experiment reads it.
- **inert** (common random numbers only, in a world that replays a seed): a *probe* evaluates the
  center with a block of parameters moved by ±ε, on the seeds of the center's last evaluation. If
  every paired experiment is bit-identical (fitness, terms and status), no parameter of the block
  has an effect there, and the block is excluded; a block that changed is split in two, its first
  half probed, and the second probed too unless the first was unchanged (then the second holds
  what changed the block and is split at once) — binary splitting down to single parameters
  (group testing). The block size follows the share
  of inert parameters found so far in the run (a block is at least as likely inert as not), so
  where most parameters are inert most cost a fraction of an evaluation, and where few are each
  costs about one. Every ``inert_recheck`` iterations the inert set is probed again at the
  current center (one evaluation while nothing changed); a parameter that came into effect is
  included again. Probes count against the session's budget, at most ``inert_share`` of it, and
  are journaled with the role ``probe``.
- **transfer**: a session started from a run directory (``start.from=RUN_DIR``) starts with that
  run's frozen set for the same strategy (results.json ``layers.N.frozen_by``) — how relevance
  learned in a simulator with common random numbers reaches a robot or a world without them.

``frozen_by`` (results.json, per layer) says where each frozen parameter's evidence came from:
``unread``, ``inert``, ``evidence`` (pgrc's evidence rule), ``paper`` (the paper's rule) or
``start.from RUN_DIR (<its evidence there>)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

MAX_BLOCK = 8  # the largest block a probe moves at once


@dataclass
class Prevalence:
    """The run's count of parameters probed individually-or-in-blocks and found inert: the block size."""

    tested: int = 0
    inert: int = 0

    def block_size(self) -> int:
        """The largest b with q̂^b ≥ 1/2 (q̂ = (inert + 1)/(tested + 2)): a block of b is at least as
        likely inert as not, so probing it is worth it (Dorfman's regime); 1 while q̂ < 0.71."""
        q = (self.inert + 1) / (self.tested + 2)
        return max(1, min(MAX_BLOCK, int(math.floor(math.log(0.5) / math.log(q))))) if q < 1 else MAX_BLOCK


@dataclass
class Probe:
    """One block to probe: the parameters moved, the probe point, and whether it finds or re-checks."""

    block: list[int]
    x: np.ndarray
    kind: str  # find | recheck
    sibling: list[int] = field(default_factory=list)  # the other half of a block that changed


@dataclass
class Exactness:
    """One session's exact relevance: what it read, what it froze and why, the probes to make."""

    names: list[str]
    mask: np.ndarray  # the session's learned parameters
    kinds: frozenset[str]  # the optimizer's exact_relevance, less what the run cannot do
    probe_cap: int  # at most this many probe evaluations
    recheck: int  # iterations between re-checks (0: never)
    rng: np.random.Generator
    prevalence: Prevalence
    read: np.ndarray = field(init=False)
    entered: set[str] = field(default_factory=set)  # groups some experiment read from
    frozen: dict[int, str] = field(default_factory=dict)  # excluded parameter → its evidence
    soft: dict[int, str] = field(default_factory=dict)  # transferred into the evidence rule's frozen set
    pending: list[tuple[list[int], str, list[int]]] = field(default_factory=list)  # (block, kind, sibling) to probe
    untested: set[int] = field(default_factory=set)  # not yet probed for inertness
    probes: int = 0  # probe evaluations made
    last_recheck: int = 0
    changes: list[str] = field(default_factory=list)  # what the last round did, for the run's messages

    def __post_init__(self) -> None:
        self.read = np.zeros(len(self.names), bool)
        self.groups = [n.partition(".")[0] for n in self.names]
        self.untested = {int(j) for j in np.flatnonzero(self.mask)} if "inert" in self.kinds else set()

    # -- transfer ----------------------------------------------------------------------------

    def transfer(self, optimizer: Any, frozen: dict[str, str], source: str) -> None:
        """Start with ``frozen`` ({name: evidence}, a run's results.json ``frozen_by``): unread and
        inert ones excluded (probed again under common random numbers), the others frozen by the
        evidence rule (which may re-admit them)."""
        index = {n: j for j, n in enumerate(self.names)}
        hard, soft = [], []
        for name, why in frozen.items():
            j = index.get(name)
            if j is None or not self.mask[j]:
                continue
            base = kind_of(why)
            reason = f"start.from {source} ({base})"
            if base in ("unread", "inert"):
                self.frozen[j] = reason
                self.untested.discard(j)
                hard.append(j)
            else:
                self.soft[j] = reason
                soft.append(j)
        if hard:
            optimizer.exclude(hard)
        if soft:
            active = np.array(optimizer.active, bool).copy()
            active[soft] = False
            optimizer.active = active

    def restore(self, optimizer: Any) -> None:
        """A new optimizer for the session (the hand-over): freeze again what was frozen."""
        if self.frozen:
            optimizer.exclude(sorted(self.frozen))
        if self.soft:
            active = np.array(optimizer.active, bool).copy()
            active[sorted(self.soft)] = False
            optimizer.active = active

    # -- unread ------------------------------------------------------------------------------

    def note(self, outcomes: list[Any], names: list[str]) -> None:
        """An evaluation's experiments: what they read (an experiment that does not know: nothing)."""
        if "unread" not in self.kinds and "transfer" not in self.kinds:
            return
        for o in outcomes:
            if o.unread is None:
                continue
            unread = set(o.unread)
            for j, n in enumerate(names):
                if n not in unread:
                    self.read[j] = True
                    self.entered.add(self.groups[j])

    def unread_changes(self) -> tuple[list[int], list[int]]:
        """(exclude, include): parameters of the session no experiment read though their group was
        read from, and excluded-as-unread ones an experiment has read since."""
        out, back = [], []
        if "unread" in self.kinds:
            for j in np.flatnonzero(self.mask & ~self.read):
                if self.groups[j] in self.entered and int(j) not in self.frozen:
                    self.frozen[int(j)] = "unread"
                    self.untested.discard(int(j))
                    out.append(int(j))
        for j, why in list(self.frozen.items()):
            if kind_of(why) == "unread" and self.read[j]:
                del self.frozen[j]
                if "inert" in self.kinds:
                    self.untested.add(j)
                back.append(j)
        return out, back

    # -- inert -------------------------------------------------------------------------------

    def plan(self, center: np.ndarray, eps: np.ndarray, active: np.ndarray, iteration: int, room: int) -> list[Probe]:
        """The probes of the next round at ``center`` (the point of the reference evaluation), at most
        ``room`` of them and within ``probe_cap``."""
        if "inert" not in self.kinds:
            return []
        if not self.pending:
            todo = sorted(j for j in self.untested if active[j] and j not in self.frozen)
            if todo:
                b = self.prevalence.block_size()
                self.pending = [(todo[i:i + b], "find", []) for i in range(0, len(todo), b)]
                self.untested -= set(todo)
            elif self.recheck and iteration - self.last_recheck >= self.recheck:
                inert = sorted(j for j, why in self.frozen.items() if kind_of(why) == "inert")
                self.last_recheck = iteration
                self.pending = [(inert[i:i + MAX_BLOCK], "recheck", []) for i in range(0, len(inert), MAX_BLOCK)]
        n = max(0, min(len(self.pending), room, self.probe_cap - self.probes))
        out = []
        for block, kind, sibling in self.pending[:n]:
            x, moved = self._move(center, eps, block)
            if moved:
                out.append(Probe(moved, x, kind, sibling))
            elif sibling:  # nothing to move: the sibling is probed as a block of its own
                self.pending.append((sibling, kind, []))
            if kind == "find":  # a parameter that cannot be moved here is probed again later
                self.untested |= set(block) - set(moved)
        del self.pending[:n]  # out of probe budget, what is not resolved stays learned
        return out

    def _move(self, center: np.ndarray, eps: np.ndarray, block: list[int]) -> tuple[np.ndarray, list[int]]:
        """The center with each parameter of ``block`` moved by ±ε (a random sign, turned inward
        at a bound), and the parameters it did move."""
        x = np.array(center, float)
        moved = []
        for j in block:
            s = 1.0 if self.rng.random() < 0.5 else -1.0
            if not 0.0 <= x[j] + s * eps[j] <= 1.0:
                s = -s
            v = float(np.clip(x[j] + s * eps[j], 0.0, 1.0))
            if v != x[j]:
                x[j] = v
                moved.append(j)
        return x, moved

    def result(self, probe: Probe, same: bool) -> tuple[list[int], list[int]]:
        """A probe's verdict: (exclude, include)."""
        self.probes += 1
        block = probe.block
        if probe.kind == "find" and same:
            self.prevalence.tested += len(block)
            self.prevalence.inert += len(block)
        if same:
            # its block changed, this half did not: the other half holds what changed it (binary splitting)
            back = self._changed(probe.sibling, probe.kind) if probe.sibling else []
            if probe.kind == "find":
                for j in block:
                    self.frozen[j] = "inert"
                return list(block), back
            return [], back
        if probe.sibling:
            self.pending.append((probe.sibling, probe.kind, []))  # unknown yet: probed as a block
        return [], self._changed(block, probe.kind)

    def _changed(self, block: list[int], kind: str) -> list[int]:
        """A block known to hold a parameter in effect: a single one is found (a re-check includes
        it again); a larger one is split, its first half probed, the second held as its sibling."""
        if len(block) == 1:
            if kind == "find":
                self.prevalence.tested += 1
                return []
            del self.frozen[block[0]]
            return list(block)
        half = (len(block) + 1) // 2
        self.pending.insert(0, (block[:half], kind, block[half:]))
        return []

    # -- what results.json says ---------------------------------------------------------------

    def frozen_by(self, active: np.ndarray, rule: str) -> dict[int, str]:
        """Every frozen parameter of the session and its evidence."""
        out = {}
        for j in np.flatnonzero(self.mask & ~np.asarray(active, bool)):
            j = int(j)
            out[j] = self.frozen.get(j) or self.soft.get(j) or rule
        return out


def kind_of(why: str) -> str:
    """The evidence behind a ``frozen_by`` entry, through any number of transfers."""
    while why.startswith("start.from ") and why.endswith(")") and "(" in why:
        why = why[why.index("(") + 1:-1]
    return why


def same_outcomes(probe: list[dict[str, Any]], reference: list[dict[str, Any]]) -> bool:
    """Whether two evaluations' experiments are pairwise bit-identical: same seeds, fitness, terms, status."""
    if len(probe) != len(reference):
        return False
    return all(a["seed"] == b["seed"] and a["status"] == b["status"] == "ok" and a["fitness"] == b["fitness"]
               and a["terms"] == b["terms"] for a, b in zip(probe, reference))


def frozen_by(session: Any, names: list[str], rule: str) -> dict[str, str]:
    """results.json's ``frozen_by`` of a session: {parameter: evidence}; {} when nothing is frozen."""
    active = np.asarray(session.optimizer.active, bool)
    if session.exact is not None:
        return {names[j]: why for j, why in session.exact.frozen_by(active, rule).items()}
    return {names[j]: rule for j in np.flatnonzero(session.mask & ~active)}
