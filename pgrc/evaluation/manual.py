"""Experiments scored outside the process: a person at the terminal, or a robot bridge (docs/robot-in-the-loop.md).

``evaluator=manual`` runs no simulation. For every experiment it shows what to run (the
strategy, its behavior chain, the parameters the chain reads in raw units, the experiment's seed
and its id, its number in the run) and takes back a score: the fitness terms themselves
(``kick=0.62``), or the measurements a term needs (``kick_travel=0.8 kick_angle_error=0.1 ...``),
from which the world's own fitness term computes it as in the simulator.

Two ways to answer, usable together:

- at the terminal (``evaluator.ask=terminal``, the default when stdin is a terminal): one prompt per
  experiment, with ``u`` (undo the last answer), ``l`` (later: ask again at the end of the
  batch) and ``f [reason]`` (failed: the experiment counts as failed, with the failure penalty);
- from anywhere (``evaluator.ask=bridge``): ``pgrc-ask RUN_DIR`` prints the pending experiments as JSON,
  ``pgrc-tell RUN_DIR ID key=value ...`` answers one. ``pgrc`` waits for the answers (at most
  ``evaluator.wait_s`` seconds, then it stops with status ``interrupted`` and exit code 75; ``pgrc-resume``
  goes on once answers are in).

Every answer is appended to ``RUN_DIR/answers.jsonl`` (and synced to disk) before it is used; the
experiments waiting for one are in ``RUN_DIR/pending.json``. An answer stays open to undo or
replace until its whole batch (the experiments the learner asked together) is answered. A run
driven this way is resumed like any other: journaled evaluations are replayed, answered
experiments are not asked again.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from pgrc.errors import PgrcError
from pgrc.evaluation.answers import (
    HELP,
    AnswerError,
    Scorer,
    append_answer,
    check_answer,
    read_answers,
    write_pending,
)
from pgrc.options import check_fields, option

if TYPE_CHECKING:
    from pgrc.evaluation.experiment import Job, Outcome, RunnerSpec

# pgrc-ask and pgrc-tell (pgrc/commands/manual.py) import no numpy (a bridge calls them once per
# experiment); the engine's types are imported where they are used.


# -- the evaluator ------------------------------------------------------------------------------


class ManualEvaluator:
    """Experiments scored outside pgrc: a person at the terminal, or a robot bridge through pgrc-ask and
    pgrc-tell (docs/robot-in-the-loop.md)."""

    #: a robot or a person cannot replay an experiment's seed: PG-RC probes no parameter for inertness
    replays_seeds = False

    @dataclass
    class Options:
        ask: str = option("auto", "terminal | bridge | auto (terminal when stdin is a terminal)",
                          choices=("auto", "terminal", "bridge"))
        wait_s: float = option(math.inf, "bridge: seconds to wait for answers, then stop (resume later)", low=0,
                               inf="wait for ever")
        poll_s: float = option(0.5, "bridge: seconds between reads of answers.jsonl (below 0.01 a busy loop)",
                               low=0.01, high=3600)

        def __post_init__(self) -> None:
            check_fields(self, "evaluator")  # each field against its bounds (option metadata)

    def __init__(self, spec: RunnerSpec, registry: Any = None, workers: int = 1, **options: Any) -> None:
        self.options = self.Options(**options)
        self.spec = spec
        self.registry = registry
        self.run_dir: Path | None = None
        self.strategies: dict[str, list[str]] = {}
        self.count = 0
        self.scorer: Scorer | None = None

    def attach(self, context: dict[str, Any]) -> None:
        self.run_dir = Path(context["run_dir"])
        self.strategies = dict(context.get("strategies") or {})
        self.registry = self.registry or context.get("registry")

    def _scorer(self) -> Scorer:
        if self.scorer is None:
            if self.registry is None:
                from pgrc.evaluation.experiment import import_plugins
                from pgrc.plugins import load_registry

                self.registry = load_registry(import_plugins(self.spec.plugins))
            world = self.registry.scenario(self.spec.scenario).world
            self.scorer = Scorer(self.registry, world, self.spec.failure_penalty)
        return self.scorer

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        numbers = list(range(self.count, self.count + len(jobs)))
        self.count += len(jobs)
        return self.run_numbered(jobs, numbers)

    def close(self) -> None:
        pass

    def entry(self, job: Job, number: int) -> dict[str, Any]:
        scorer = self._scorer()
        groups = {g for b in job.chain for g in self.registry.behavior(b, scorer.world).groups}
        names = [n for n, c in self.strategies.items() if tuple(c[: len(job.chain)]) == tuple(job.chain)]
        return {
            "id": number + 1,
            "seed": job.seed,
            "strategies": names,
            "chain": list(job.chain),
            "roles": [r for _, r, _ in scorer.roles(job.chain)],
            "params": {k: v for k, v in job.params.items() if k.split(".", 1)[0] in groups},
            "terms": dict(job.weights),
            "measurements": {t: scorer.needs(t, job.chain) for t in job.weights},
            "fields": scorer.fields(list(job.weights), job.chain),
        }

    def run_numbered(self, jobs: Sequence[Job], numbers: Sequence[int]) -> list[Outcome]:
        if self.run_dir is None:
            raise PgrcError("evaluator=manual needs the run directory (run it through pgrc or pgrc.api.run)")
        entries = [self.entry(j, n) for j, n in zip(jobs, numbers)]
        mode = self.options.ask
        if mode == "auto":
            mode = "terminal" if sys.stdin.isatty() else "bridge"
        answers = self._terminal(entries) if mode == "terminal" else self._bridge(entries)
        write_pending(self.run_dir, [])
        scorer = self._scorer()
        return [scorer.outcome(j, answers[e["id"]]) for j, e in zip(jobs, entries)]

    def _standing(self, entries: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
        """Answers in answers.jsonl that fit these entries (same id and seed, scoring every term)."""
        scorer = self._scorer()
        got = {}
        state = read_answers(self.run_dir)
        for e in entries:
            a = state.get(e["id"])
            if a is not None and int(a.get("seed", -1)) == e["seed"] and not scorer.check(e, a):
                got[e["id"]] = a
        return got

    def _bridge(self, entries: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
        from pgrc.runs import interrupt

        got = self._standing(entries)
        if len(got) == len(entries):
            return got
        write_pending(self.run_dir, entries)
        ids = [e["id"] for e in entries if e["id"] not in got]
        print(f"pgrc: waiting for {len(ids)} experiment(s) scored outside (ids {ids[0]}–{ids[-1]}): "
              f"'pgrc-ask {self.run_dir}' lists them, 'pgrc-tell {self.run_dir} ID key=value ...' answers",
              file=sys.stderr, flush=True)
        deadline = time.monotonic() + self.options.wait_s
        while len(got) < len(entries):
            if time.monotonic() >= deadline:
                print(f"pgrc: no answer within evaluator.wait_s={self.options.wait_s:g} s; stopping. Answer with "
                      f"pgrc-tell, then 'pgrc-resume {self.run_dir}'", file=sys.stderr, flush=True)
                interrupt.stop("waiting")
            time.sleep(min(self.options.poll_s, max(deadline - time.monotonic(), 0.0)))
            got = self._standing(entries)
        return got

    # -- the terminal ------------------------------------------------------------------------

    def _show(self, e: dict[str, Any], total: int, k: int) -> None:
        names = ", ".join(e["strategies"]) or "?"
        lines = [f"── experiment {e['id']} (seed {e['seed']}) · {k} of {total} in this batch · strategy {names}: "
                 f"{' › '.join(e['chain'])}", "   parameters (raw units):"]
        items = [f"{n} = {v:.6g}" for n, v in e["params"].items()]
        width = max((len(s) for s in items), default=0) + 3
        per = max(1, 96 // max(width, 1))
        for i in range(0, len(items), per):
            lines.append("     " + "".join(s.ljust(width) for s in items[i : i + per]))
        fields = e.get("fields") or {}
        for t, w in e["terms"].items():
            need = [f"{k}={_unit(fields.get(k))}" for k in e["measurements"].get(t) or []]
            lines.append(f"   term {t} (weight {w:g}): {t}=<0..1>" + (f"  or  {' '.join(need)}" if need else ""))
        roles = ", ".join(f"{r}.outcome=done|timeout|fell {r}.duration=<s>" for r in e.get("roles", []))
        lines.append(f"   optional: {roles}; u undo, l later, f [reason] failed, ? help")
        print("\n".join(lines), file=sys.stderr, flush=True)

    def _terminal(self, entries: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
        from pgrc.runs.progress import paused

        scorer = self._scorer()
        by_id = {e["id"]: e for e in entries}
        got = self._standing(entries)
        queue = [e["id"] for e in entries if e["id"] not in got]
        done: list[int] = []  # ids answered at this prompt, in order (for undo)
        with paused():
            while True:
                if not queue:
                    reply = self._input(f"all {len(entries)} experiments of this batch answered: Enter to go on, "
                                        f"u to undo the last answer > ")
                    if reply.strip().lower() in ("u", "undo") and done:
                        last = done.pop()
                        append_answer(self.run_dir, {"id": last, "seed": by_id[last]["seed"], "undo": True})
                        got.pop(last, None)
                        queue.insert(0, last)
                        continue
                    return got
                i = queue[0]
                e = by_id[i]
                self._show(e, len(entries), entries.index(e) + 1)
                reply = self._input(f"score {i}> ").strip()
                if reply in ("?", "h", "help"):
                    print(HELP, file=sys.stderr)
                    continue
                if reply.lower() in ("u", "undo"):
                    if not done:
                        print("nothing to undo in this batch", file=sys.stderr)
                        continue
                    last = done.pop()
                    append_answer(self.run_dir, {"id": last, "seed": by_id[last]["seed"], "undo": True})
                    got.pop(last, None)
                    queue.insert(0, last)
                    continue
                if reply.lower() in ("l", "later"):
                    queue.append(queue.pop(0))
                    if len(queue) == 1:
                        print("this is the last one of the batch", file=sys.stderr)
                    continue
                failed = None
                if reply.lower().split(" ", 1)[0] in ("f", "fail", "failed"):
                    failed = reply.split(" ", 1)[1] if " " in reply else ""
                try:
                    answer = check_answer(e, reply.split() if failed is None else (), failed=failed, scorer=scorer)
                except AnswerError as exc:
                    print(f"  {exc}", file=sys.stderr)
                    continue
                answer["by"] = "terminal"
                append_answer(self.run_dir, answer)
                got[i] = answer
                done.append(i)
                queue.pop(0)
                from pgrc.evaluation.experiment import Job

                o = scorer.outcome(Job(tuple(e["chain"]), e["params"], e["terms"], e["seed"]), answer)
                print(f"  experiment {i}: fitness {o.fitness:.4f} ({o.status}; "
                      + ", ".join(f"{k} {v:.3f}" for k, v in o.terms.items()) + ")", file=sys.stderr)

    def _input(self, prompt: str) -> str:
        from pgrc.runs import interrupt

        try:
            return input(prompt)
        except EOFError:
            print("\npgrc: end of input; stopping (answers so far are kept; pgrc-resume goes on)", file=sys.stderr)
            interrupt.stop("waiting")
            raise


def _unit(info: dict[str, Any] | None) -> str:
    """What a measurement's prompt shows after ``key=``: its unit, or true|false."""
    info = info or {}
    return "<true|false>" if info.get("kind") == "bool" else f"<{info['unit']}>" if info.get("unit") else ""
