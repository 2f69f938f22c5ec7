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

MIN_CONFIRM = 3  # evaluations of each of the two points a confirmation compares, at least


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
        """Each session's result (``selection.rule=race``): its candidates re-evaluated on fresh seeds;
        a challenger replaces the incumbent only if it is better at ``selection.confidence``
        (``pgrc.learning.race``). With ``selection.race=confirm`` every candidate is first screened on
        ``selection.screen`` paired evaluations and the leading challenger alone is then confirmed
        against the incumbent on seeds of its own; ``all`` races every candidate on every seed.
        ``best`` keeps the best noisy center."""
        sel = self.cfg.selection
        if sel.rule != "race":
            return
        fresh, slots, screened = race.FreshSeeds(), [], {}
        for s in sessions:
            room = s.budget - s.used
            if sel.budget is not None:  # the user's cap on the race (an expensive evaluator)
                room = min(room, int(sel.budget))
            cands = self._candidates(s)
            reused = [self._reusable(s, x) for _, x in cands]
            if sel.race == "confirm" and len(cands) > 2:
                while len(cands) > 2 and self._screen_cost(reused) + 2 * MIN_CONFIRM > room:
                    cands, reused = cands[:-1], reused[:-1]  # too little room: the best ones first
            if sel.race == "confirm" and len(cands) > 2:
                new = [max(0, sel.screen - len(r)) for r in reused]
                screened[s.plan.id] = room - sum(new)  # what the confirmation may spend
                evals = sel.screen
            else:
                evals = self._race_evaluations([len(r) for r in reused], room, sel.evaluations)
                while len(cands) >= 2 and evals < 1:  # too little room for every candidate: the best ones first
                    cands, reused = cands[:-1], reused[:-1]
                    evals = self._race_evaluations([len(r) for r in reused], room, sel.evaluations)
                new = [max(0, evals - len(r)) for r in reused]
            if len(cands) < 2:
                continue
            fresh.add(s.plan.id, [x for _, x in cands], new)
            s.race_cost = {"evaluations": sum(new), "experiments": sum(new) * self.cfg.repeats,
                           "reused": sum(min(len(r), evals) for r in reused)}
            for ci, (label, x) in enumerate(cands):
                slots.append((s, ci, label, x, new[ci], reused[ci][:evals]))
        if not fresh.items:
            return
        by_id = {s.plan.id: s for s in sessions}
        recs = fresh.split(self._evaluate([self._race_request(by_id[sid], x, e) for sid, _, e, x in fresh.items]))
        by_session: dict[str, list[dict[str, Any]]] = {}
        for s, ci, label, x, evals, old in slots:
            rs = recs.get(s.plan.id, [])
            rs = rs[ci] if ci < len(rs) else []
            exps = [f for o in old for f in o] + [float(e["fitness"]) for r in rs for e in r["experiments"]]
            by_session.setdefault(s.plan.id, []).append(
                {"label": label, "x": x, "experiments": exps, "evaluations": evals, "reused": len(old), "session": s})
        finals = self._confirm({sid: by_session[sid] for sid in screened if sid in by_session}, screened)
        for sid, cands in by_session.items():
            s = cands[0]["session"]
            if sid in finals:
                pair, v = finals[sid]
                for c in cands:
                    c["screen"] = float(np.mean(c["experiments"])) if c["experiments"] else math.nan
                chosen = cands.index(pair[v.chosen])
                means = {id(c): m for c, m in zip(pair, v.means)}
                adv = {id(pair[1]): (v.advantages[1], v.lower_bounds[1])}
                rows = [(c, means.get(id(c), c["screen"]), *adv.get(id(c), (0.0 if c is pair[0] else math.nan, math.nan)))
                        for c in cands]
                tested, n_exps = v.tested, len(pair[v.chosen]["confirm"])
                what = (f"screened {len(cands)} candidates on {self.cfg.selection.screen} evaluations each, then "
                        f"its {pair[1]['label']} against its {pair[0]['label']} on {pair[0]['confirm_evaluations']} more")
            else:
                v = race.decide([c["experiments"] for c in cands], sel.confidence)
                chosen = v.chosen
                rows = [(c, v.means[i], v.advantages[i], v.lower_bounds[i]) for i, c in enumerate(cands)]
                tested, n_exps, what = v.tested, len(cands[chosen]["experiments"]), ""
            best = cands[chosen]
            s.result_x, s.result_fitness = np.array(best["x"], float), rows[chosen][1]
            s.race = [{"candidate": c["label"], "fitness": m, "evaluations": c["evaluations"] + c.get("confirm_evaluations", 0),
                       "reused": c["reused"], "advantage": None if math.isnan(a) else a,
                       "lower_bound": None if math.isnan(lb) else lb, "chosen": i == chosen,
                       "params": self.space.as_dict(c["x"]),
                       **({"screen_fitness": c["screen"], "confirmed": "confirm" in c} if "screen" in c else {})}
                      for i, (c, m, a, lb) in enumerate(rows)]
            if not tested:
                why = " (too few experiments to test a challenger)" if sel.confidence > 0 else ""
            else:
                why = (" (no challenger beat it)" if chosen == 0 else
                       f" (+{rows[chosen][2]:.4f} over the {cands[0]['label']})")
            cost = s.race_cost
            spent = (f"; the race cost {cost['evaluations']} evaluations ({cost['experiments']} experiments)"
                     + (f", {cost['reused']} earlier evaluations reused" if cost["reused"] else ""))
            self.emit("message", f"{sid}: returns its {best['label']}{why}: race mean {rows[chosen][1]:.4f} "
                                  f"over {n_exps} experiments; {cands[0]['label']} {rows[0][1]:.4f}"
                                  + (f"; {what}" if what else "") + spent)

    def _confirm(self, by_session: dict[str, list[dict[str, Any]]], room: dict[str, int]) -> dict[str, Any]:
        """``selection.race=confirm``, its second stage: per screened session, the challenger with the
        best screening mean against the incumbent, on seeds past the screening's (one batch for all
        sessions), and the race's test of that one challenger. Returns {session: (pair, Verdict)};
        each of the pair gets ``confirm`` (its experiments) and ``confirm_evaluations``."""
        sel = self.cfg.selection
        fresh, pairs = race.FreshSeeds(), {}
        for sid, cands in by_session.items():
            s = cands[0]["session"]
            inc = cands[0]
            leader = max(cands[1:], key=lambda c: float(np.mean(c["experiments"])) if c["experiments"] else -math.inf)
            n = self._race_evaluations([0, 0], room[sid], sel.evaluations)
            pairs[sid] = [inc, leader]
            for c in pairs[sid]:
                c["confirm_evaluations"] = n
            fresh.add(sid, [inc["x"], leader["x"]], [n, n], first=sel.screen)
            s.race_cost["evaluations"] += 2 * n
            s.race_cost["experiments"] += 2 * n * self.cfg.repeats
        if not fresh.items:
            return {}
        by_id = {cands[0]["session"].plan.id: cands[0]["session"] for cands in by_session.values()}
        recs = fresh.split(self._evaluate([self._race_request(by_id[sid], x, e) for sid, _, e, x in fresh.items]))
        out = {}
        for sid, pair in pairs.items():
            for c, rs in zip(pair, recs.get(sid, [[], []])):
                c["confirm"] = [float(e["fitness"]) for r in rs for e in r["experiments"]]
            out[sid] = (pair, race.decide([np.array(c["confirm"]) for c in pair], sel.confidence))
        return out

    def _race_request(self, s: Session, x: np.ndarray, e: int) -> Request:
        """A race's evaluation ``e`` of ``x``. With ``selection.lookahead`` (off by default) a session
        that does not end its chain judges its candidates on whole chains, every term scored: its
        strategies' chains in turn (evaluation ``e`` runs strategy ``e`` mod their number, the same for
        every candidate, so the pairs stay paired), the later behaviors at their start values. It
        learned on its own terms (a walk on f_WG); what it returns must not spoil what follows."""
        if not self.cfg.selection.lookahead or self.cfg.fitness.whole_chain or self._ends_chain(s):
            return Request(s, x, "race", 0, seed_iteration=e)
        names = sorted(s.plan.strategies)
        chain = tuple(self.strategies[names[e % len(names)]])
        return Request(s, x, "race", 0, seed_iteration=e, chain=chain, weights=self.layer_terms[len(chain)])

    def _candidates(self, s: Session) -> list[tuple[str, np.ndarray]]:
        """A session's race: its incumbent first. In a chain's last session ⁰X is the incumbent with
        ``selection.incumbent=chain_start``; with ``start`` (the default) the session's own start is,
        and ⁰X a challenger unless the hand-over already compared the two."""
        sel = self.cfg.selection
        if not self._ends_chain(s):
            return s.race_candidates(sel.candidates)
        if sel.incumbent == "chain_start":
            return s.race_candidates(sel.candidates, self.x0)
        return s.race_candidates(sel.candidates, None if s.handover is not None else self.x0, chain_incumbent=False)

    def _screen_cost(self, reused: list[list[list[float]]]) -> int:
        return sum(max(0, self.cfg.selection.screen - len(r)) for r in reused)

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
