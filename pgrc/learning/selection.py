"""The end of a session and the start of the next: the race that picks each session's result
(``selection.rule=race``, with the earlier evaluations it may reuse) and the hand-over that lets a
chain's last session start from ⁰X (``selection.handover``) — docs/algorithm.md, "The race" and
"The hand-over".

``Selection`` is a part of ``pgrc.learning.learner.Learner`` (its base class): its methods use the
learner's configuration, plan and parameter space, and evaluate through ``_evaluate``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pgrc.learning import race
from pgrc.learning.session import Request, Session


class Selection:
    """The race and the hand-over of ``Learner`` (which sets ``cfg``, ``plan``, ``space``, ``x0`` and
    provides ``_evaluate``, ``_optimizer`` and ``emit``)."""

    def _handover(self, sessions: list[Session]) -> None:
        """``selection.handover`` (beyond the paper): a chain's last session, which scores every
        term of its strategy, starts from ⁰X instead of the previous layers' result when ⁰X is
        better with evidence: ``selection.handover_evaluations`` fresh evaluations of each on the
        same seeds (counted against the session's budget), judged as the race judges a challenger
        (``pgrc.learning.race.decide`` at ``selection.confidence``; the previous layers' result is the
        incumbent). The earlier layers learned on their own terms (the walk, the control), and what
        serves them can serve the last behavior worse (docs/algorithm.md, "The hand-over")."""
        n = self.cfg.selection.handover_evaluations
        todo = [s for s in sessions if s.plan.parent and self._ends_chain(s) and s.mask.any()
                and not np.allclose(s.x0, self.x0, atol=1e-12) and s.budget - s.reserve - s.used >= 2 * n + 2]
        if not todo:
            return
        fresh = race.FreshSeeds()
        for s in todo:
            fresh.add(s.plan.id, [s.x0, self.x0], [n, n])
        by_id = {s.plan.id: s for s in todo}
        recs = fresh.split(self._evaluate([Request(by_id[sid], x, "handover", 0, seed_iteration=e)
                                           for sid, _, e, x in fresh.items]))
        for s in todo:
            mine = recs[s.plan.id]  # [the session's start's records, ⁰X's]
            own, chain = ([float(e["fitness"]) for r in mine[i] for e in r["experiments"]] for i in (0, 1))
            for i, x in ((0, s.x0), (1, self.x0)):  # per evaluation: what the race may count where seeds pair nothing
                s.unselected += [(np.array(x, float), [float(e["fitness"]) for e in r["experiments"]]) for r in mine[i]]
            verdict = race.decide([np.array(own), np.array(chain)], self.cfg.selection.confidence)
            keep = verdict.chosen == 1
            s.handover = {"start": verdict.means[0], "chain start": verdict.means[1], "evaluations": n,
                          "lower_bound": None if not math.isfinite(verdict.lower_bounds[1]) else verdict.lower_bounds[1],
                          "kept": "chain start" if keep else "start"}
            if keep:
                s.x0 = self.x0.copy()
                s.optimizer = self._optimizer(s.plan, s.x0, s.mask)
                if s.exact is not None:
                    s.exact.restore(s.optimizer)

    def _ends_chain(self, s: Session) -> bool:
        """Whether ``s`` is a chain's last session (no session of a later layer starts from it)."""
        return all(p.parent != s.plan.id for p in self.plan.sessions())

    def _race(self, sessions: list[Session]) -> None:
        """Each session's result (``selection.rule=race``): its candidates re-evaluated on the same
        fresh seeds; a challenger replaces the incumbent only if it is better at
        ``selection.confidence`` (``pgrc.learning.race``). ``best`` keeps the best noisy center."""
        sel = self.cfg.selection
        if sel.rule != "race":
            return
        fresh, slots = race.FreshSeeds(), []
        for s in sessions:
            room = s.budget - s.used
            if sel.budget is not None:  # the user's cap on the race (an expensive evaluator)
                room = min(room, int(sel.budget))
            leaf = self._ends_chain(s)  # the chain's last session scores every term: ⁰X is its incumbent
            cands = s.race_candidates(sel.candidates, self.x0 if leaf else None)
            reused = [self._reusable(s, x) for _, x in cands]
            evals = self._race_evaluations([len(r) for r in reused], room, sel.evaluations)
            while len(cands) >= 2 and evals < 1:  # too little room for every candidate: the best ones first
                cands, reused = cands[:-1], reused[:-1]
                evals = self._race_evaluations([len(r) for r in reused], room, sel.evaluations)
            if len(cands) < 2:
                continue
            new = [max(0, evals - len(r)) for r in reused]
            fresh.add(s.plan.id, [x for _, x in cands], new)
            s.race_cost = {"evaluations": sum(new), "experiments": sum(new) * self.cfg.repeats,
                           "reused": sum(min(len(r), evals) for r in reused)}
            for ci, (label, x) in enumerate(cands):
                slots.append((s, ci, label, x, new[ci], reused[ci][:evals]))
        if not fresh.items:
            return
        sessions_by_id = {s.plan.id: s for s in sessions}
        recs = fresh.split(self._evaluate([Request(sessions_by_id[sid], x, "race", 0, seed_iteration=e)
                                           for sid, _, e, x in fresh.items]))
        by_session: dict[str, list[dict[str, Any]]] = {}
        for s, ci, label, x, evals, old in slots:
            rs = recs.get(s.plan.id, [])
            rs = rs[ci] if ci < len(rs) else []
            exps = [f for o in old for f in o] + [float(e["fitness"]) for r in rs for e in r["experiments"]]
            by_session.setdefault(s.plan.id, []).append(
                {"label": label, "x": x, "experiments": exps, "evaluations": evals, "reused": len(old), "session": s})
        for sid, cands in by_session.items():
            s = cands[0]["session"]
            v = race.decide([c["experiments"] for c in cands], sel.confidence)
            best = cands[v.chosen]
            s.result_x, s.result_fitness = np.array(best["x"], float), v.means[v.chosen]
            s.race = [{"candidate": c["label"], "fitness": v.means[i], "evaluations": c["evaluations"],
                       "reused": c["reused"], "advantage": v.advantages[i], "lower_bound": None if math.isnan(v.lower_bounds[i]) else
                       v.lower_bounds[i], "chosen": i == v.chosen, "params": self.space.as_dict(c["x"])}
                      for i, c in enumerate(cands)]
            if not v.tested:
                why = " (too few experiments to test a challenger)" if sel.confidence > 0 else ""
            else:
                why = (" (no challenger beat it)" if v.chosen == 0 else
                       f" (+{v.advantages[v.chosen]:.4f} over the {cands[0]['label']})")
            cost = s.race_cost
            spent = (f"; the race cost {cost['evaluations']} evaluations ({cost['experiments']} experiments)"
                     + (f", {cost['reused']} earlier evaluations reused" if cost["reused"] else ""))
            self.emit("message", f"{sid}: returns its {best['label']}{why}: race mean {v.means[v.chosen]:.4f} "
                                  f"over {len(best['experiments'])} experiments; {cands[0]['label']} {v.means[0]:.4f}"
                                  + spent)

    def _reusable(self, s: Session, x: np.ndarray) -> list[list[float]]:
        """The earlier evaluations of ``x`` the race may count as its own (``selection.reuse``): only
        those no selection looked at (the start's, the hand-over's; a center's learning evaluation
        chose it, so it is optimistic). They were made on other seeds: where seeds can be replayed
        their pairs pair nothing (valid, less powerful); on a robot no seed pairs anything anyway."""
        if not self.cfg.selection.reuse:
            return []
        return [f for y, f in s.unselected if np.allclose(y, x, atol=1e-12) and len(f) == self.cfg.repeats]

    @staticmethod
    def _race_evaluations(reused: list[int], room: int, per_candidate: int) -> int:
        """Evaluations per candidate (reused ones included): ``selection.evaluations`` if given, else
        as many as ``room`` new evaluations allow."""
        def cost(e: int) -> int:
            return sum(max(0, e - r) for r in reused)

        e = 0
        while cost(e + 1) <= room and e < (per_candidate or 10000):
            e += 1
        return e
