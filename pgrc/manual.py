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

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from .errors import PgrcError
from .options import check_fields, option

if TYPE_CHECKING:
    from .experiment import Job, Outcome, RunnerSpec
    from .world import Trace

# pgrc-ask and pgrc-tell import no numpy (a bridge calls them once per experiment); the engine's
# types are imported where they are used.

PENDING = "pending.json"
ANSWERS = "answers.jsonl"
#: measurement keys that are not phase data: "<role>.outcome" (done | timeout | fell) and "<role>.duration" (s)
PHASE_KEYS = ("outcome", "duration")
OUTCOMES = ("done", "timeout", "fell")
HELP = ("answer with the fitness terms (kick=0.6) or the measurements they need (kick_travel=0.8 ...), "
        "separated by spaces; u = undo the last answer, l = later (ask again at the end of the batch), "
        "f [reason] = failed, ? = this help")


# -- answers: parsing, checking, scoring -------------------------------------------------------


def parse_value(key: str, text: str) -> Any:
    """A measurement value: a number, true/false/yes/no, or an outcome for ``<role>.outcome``."""
    if key.endswith(".outcome"):
        if text not in OUTCOMES:
            raise ValueError(f"{key}={text!r}: an outcome is one of {', '.join(OUTCOMES)}")
        return text
    low = text.strip().lower()
    if low in ("true", "yes", "y"):
        return True
    if low in ("false", "no", "n"):
        return False
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{key}={text!r} is not a number (nor true/false)") from None
    if not math.isfinite(value):
        raise ValueError(f"{key}={text!r} must be finite")
    return value


def parse_pairs(words: Sequence[str]) -> dict[str, Any]:
    out = {}
    for w in words:
        if "=" not in w:
            raise ValueError(f"{w!r}: give key=value (e.g. kick=0.6)")
        k, v = w.split("=", 1)
        out[k.strip()] = parse_value(k.strip(), v.strip())
    return out


class Scorer:
    """Turns an answer into an ``Outcome`` with the world's own fitness terms."""

    def __init__(self, registry: Any, world: str, failure_penalty: float = 0.0) -> None:
        # registry None: check() of answers that give every term needs no plugin
        self.registry, self.world, self.failure_penalty = registry, world, failure_penalty
        self._needs: dict[tuple[str, tuple[str, ...]], list[str]] = {}

    def roles(self, chain: Sequence[str]) -> list[tuple[str, str, float]]:
        out = []
        for b in chain:
            cls = self.registry.behavior(b, self.world)
            out.append((b, cls.role, float(getattr(cls, "timeout", 10.0))))
        return out

    def trace(self, chain: Sequence[str], measurements: dict[str, Any]) -> Trace:
        from .world import Phase, Trace

        data = {k: v for k, v in measurements.items() if "." not in k}
        phases, t = [], 0.0
        for b, role, timeout in self.roles(chain):
            duration = float(measurements.get(f"{role}.duration", 0.0))
            outcome = str(measurements.get(f"{role}.outcome", "done"))
            phases.append(Phase(b, role, t, t + duration, outcome, {"timeout": timeout, **data}))
            t += duration
        summary = {k: v for k, v in measurements.items() if isinstance(v, (int, float, str, bool))}
        return Trace(phases, sim_time=t, data={"summary": {"scored_by": "manual", **summary}})

    def needs(self, term: str, chain: Sequence[str]) -> list[str]:
        """The measurements ``term`` reads: its score is taken once on a probe record whose phase
        data answers every key (with 0) and notes the keys asked for (``d[k]``, ``k in d``);
        keys read with ``d.get`` are optional and not listed."""
        key = (term, tuple(chain))
        if key not in self._needs:
            trace = self.trace(chain, {})
            asked: list[str] = []
            for ph in trace.phases:
                ph.data = _Probe(ph.data, asked)
            try:
                self.registry.term(term, self.world)().score(trace)
            except Exception:  # a term that cannot score a probe: whatever it asked so far
                pass
            self._needs[key] = list(dict.fromkeys(asked))
        return self._needs[key]

    def check(self, entry: dict[str, Any], answer: dict[str, Any]) -> str:
        """'' if ``answer`` scores every term of ``entry``; else what is missing or unknown."""
        if answer.get("failed") is not None:
            return ""
        terms, meas = answer.get("terms") or {}, answer.get("measurements") or {}
        known = set(entry["terms"]) | {k for t in entry["terms"] for k in entry["measurements"].get(t, [])}
        known |= {f"{r}.{k}" for r in entry.get("roles", []) for k in PHASE_KEYS}
        unknown = [k for k in list(terms) + list(meas) if k not in known]
        if unknown:
            return f"unknown key {unknown[0]!r}; this experiment takes {', '.join(sorted(known))}"
        for t in entry["terms"]:
            if t in terms:
                if not isinstance(terms[t], (int, float)) or isinstance(terms[t], bool):
                    return f"term {t}={terms[t]!r} must be a number"
                if not 0.0 <= float(terms[t]) <= 1.0:
                    return f"term {t}={terms[t]!r} is outside [0, 1] (a fitness term scores from 0 to 1)"
                continue
            missing = [k for k in entry["measurements"].get(t, []) if k not in meas]
            if missing:
                return f"term {t!r}: give {t}=<value> or its measurements; missing {', '.join(missing)}"
        return ""

    def outcome(self, job: Job, answer: dict[str, Any]) -> Outcome:
        from .experiment import Outcome

        wall = float(answer.get("wall_time") or 0.0)
        if answer.get("failed") is not None:
            return Outcome(job.seed, self.failure_penalty, {}, 0.0, wall, "failed",
                           f"scored outside: failed ({answer['failed'] or 'no reason given'})")
        given = dict(answer.get("terms") or {})
        meas = dict(answer.get("measurements") or {})
        trace = self.trace(job.chain, meas)
        terms: dict[str, float] = {}
        for name in job.weights:
            if name in given:
                terms[name] = float(given[name])
            else:
                terms[name] = float(self.registry.term(name, self.world)().score(trace))
        trace.data["summary"].update({f"answer_{k}": float(v) for k, v in given.items()})
        fitness = sum(job.weights[n] * v for n, v in terms.items())
        return Outcome(job.seed, fitness, terms, trace.sim_time, wall, "ok", "", trace)


class _Probe(dict):
    """Phase data for ``Scorer.needs``: every missing key reads as 0 and is noted."""

    def __init__(self, data: dict[str, Any], asked: list[str]) -> None:
        super().__init__(data)
        self.asked = asked

    def __missing__(self, key: str) -> int:
        self.asked.append(key)
        return 0

    def __contains__(self, key: object) -> bool:
        if not dict.__contains__(self, key):
            self.asked.append(str(key))
        return True


def terms_from(words: dict[str, Any], terms: Sequence[str]) -> dict[str, Any]:
    """Split parsed key=value pairs into an answer: term values and measurements."""
    return {"terms": {k: v for k, v in words.items() if k in terms},
            "measurements": {k: v for k, v in words.items() if k not in terms}}


# -- the files ----------------------------------------------------------------------------------


class AnswerConflict(PgrcError):
    """An answer that would silently replace or withdraw what is not there (pgrc-tell)."""


def append_answer(run_dir: Path, answer: dict[str, Any], standing: str = "any") -> None:
    """One line appended to answers.jsonl and synced: journaled before it is used.

    ``standing`` says what the experiment's standing answer must be for the line to be written,
    checked under an exclusive lock on the file so that of two concurrent tells exactly one wins:
    ``any`` (no check), ``none`` (a first answer), ``some`` (an undo or a replacement)."""
    import fcntl

    from . import runfiles

    line = (json.dumps({**answer, "at": time.time()}, allow_nan=False) + "\n").encode()
    fd = runfiles.open_fd(run_dir / ANSWERS, os.O_WRONLY | os.O_APPEND | os.O_CREAT)  # never through a link
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # released when fd closes
        if standing != "any":
            held = read_answers(run_dir).get(int(answer["id"]))
            held = held if held is not None and int(held.get("seed", -1)) == int(answer["seed"]) else None
            if standing == "none" and held is not None:
                raise AnswerConflict(f"experiment {answer['id']} is answered already ({_describe(held)}); "
                                     "withdraw that answer with --undo first, or give --replace")
            if standing == "some" and held is None:
                raise AnswerConflict(f"experiment {answer['id']} has no answer to "
                                     f"{'withdraw' if answer.get('undo') else 'replace'}")
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def _describe(answer: dict[str, Any]) -> str:
    if answer.get("failed") is not None:
        return "failed"
    given = {**(answer.get("terms") or {}), **(answer.get("measurements") or {})}
    return " ".join(f"{k}={v}" for k, v in given.items()) or "empty"


def read_answers(run_dir: Path) -> dict[int, dict[str, Any]]:
    """The standing answer of each experiment id (later lines win; an undo withdraws; a torn last
    line, from a kill, is ignored)."""
    state: dict[int, dict[str, Any]] = {}
    try:
        raw = (run_dir / ANSWERS).read_bytes()
    except FileNotFoundError:
        return state
    lines = []
    for line in raw.split(b"\n")[:-1]:
        try:
            lines.append(json.loads(line))
        except ValueError:
            break
    for a in lines:
        try:
            i = int(a["id"])
        except (KeyError, TypeError, ValueError):
            continue
        if a.get("undo"):
            state.pop(i, None)
        else:
            state[i] = a
    return state


def write_pending(run_dir: Path, entries: list[dict[str, Any]]) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    from . import runfiles

    runfiles.write_atomic(run_dir / PENDING,
                          json.dumps({"pid": os.getpid(), "since": time.time(), "experiments": entries}, indent=1))


def read_pending(run_dir: Path) -> dict[str, Any]:
    try:
        return json.loads((run_dir / PENDING).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {"experiments": []}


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
        poll_s: float = option(0.5, "bridge: seconds between reads of answers.jsonl", low=0, low_open=True)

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
                from .experiment import import_plugins
                from .plugins import load_registry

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
        from . import interrupt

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
        for t, w in e["terms"].items():
            need = e["measurements"].get(t) or []
            lines.append(f"   term {t} (weight {w:g}): {t}=<0..1>" + (f"  or  {' '.join(k + '=' for k in need)}" if need else ""))
        roles = ", ".join(f"{r}.outcome=done|timeout|fell {r}.duration=<s>" for r in e.get("roles", []))
        lines.append(f"   optional: {roles}; u undo, l later, f [reason] failed, ? help")
        print("\n".join(lines), file=sys.stderr, flush=True)

    def _terminal(self, entries: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
        from .progress import paused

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
                if reply.lower().split(" ", 1)[0] in ("f", "fail", "failed"):
                    answer = {"id": i, "seed": e["seed"], "failed": reply.split(" ", 1)[1] if " " in reply else ""}
                else:
                    try:
                        answer = {"id": i, "seed": e["seed"], **terms_from(parse_pairs(reply.split()), e["terms"])}
                    except ValueError as exc:
                        print(f"  {exc}", file=sys.stderr)
                        continue
                    problem = scorer.check(e, answer)
                    if problem:
                        print(f"  {problem}", file=sys.stderr)
                        continue
                answer["by"] = "terminal"
                append_answer(self.run_dir, answer)
                got[i] = answer
                done.append(i)
                queue.pop(0)
                from .experiment import Job

                o = scorer.outcome(Job(tuple(e["chain"]), e["params"], e["terms"], e["seed"]), answer)
                print(f"  experiment {i}: fitness {o.fitness:.4f} ({o.status}; "
                      + ", ".join(f"{k} {v:.3f}" for k, v in o.terms.items()) + ")", file=sys.stderr)

    def _input(self, prompt: str) -> str:
        from . import interrupt

        try:
            return input(prompt)
        except EOFError:
            print("\npgrc: end of input; stopping (answers so far are kept; pgrc-resume goes on)", file=sys.stderr)
            interrupt.stop("waiting")
            raise


# -- pgrc-ask / pgrc-tell ---------------------------------------------------------------------


def _run_dir(text: str) -> Path:
    d = Path(text)
    if not (d / "run.json").exists():
        print(f"pgrc: error: {d} holds no pgrc run (no run.json)", file=sys.stderr)
        raise SystemExit(2)
    return d


def ask_main(argv: Sequence[str] | None = None) -> None:
    """``pgrc-ask RUN_DIR``: the experiments waiting for a score, as JSON."""
    ap = argparse.ArgumentParser(prog="pgrc-ask", description="Print the experiments of a manual run that wait "
                                 "for a score, as a JSON list (id, seed, strategies, chain, params in raw units, "
                                 "terms and their weights, the measurements each term needs).")
    ap.add_argument("run_dir")
    ap.add_argument("--unanswered", action="store_true", help="only those with no standing answer yet")
    args = ap.parse_args(argv)
    d = _run_dir(args.run_dir)
    entries = read_pending(d).get("experiments", [])
    if args.unanswered:
        state = read_answers(d)
        entries = [e for e in entries if e["id"] not in state or int(state[e["id"]].get("seed", -1)) != e["seed"]]
    print(json.dumps(entries, indent=1))


def tell_main(argv: Sequence[str] | None = None) -> None:
    """``pgrc-tell RUN_DIR ID key=value ...``: score one pending experiment."""
    ap = argparse.ArgumentParser(
        prog="pgrc-tell", description="Score one pending experiment of a manual run: the fitness terms (kick=0.6) "
        "or the measurements they need (kick_travel=0.8 ...); the answer is journaled in answers.jsonl before "
        "pgrc uses it.")
    ap.add_argument("run_dir")
    ap.add_argument("id", help="the experiment id (from pgrc-ask), or 'next': the first one without an answer")
    ap.add_argument("values", nargs="*", help="key=value: terms or measurements")
    ap.add_argument("--failed", metavar="REASON", nargs="?", const="", default=None,
                    help="the experiment failed (it counts with the failure penalty)")
    how = ap.add_mutually_exclusive_group()
    how.add_argument("--undo", action="store_true", help="withdraw the standing answer (before its batch is used)")
    how.add_argument("--replace", action="store_true",
                     help="replace the standing answer (without it, an experiment answered already is refused)")
    args = ap.parse_intermixed_args(argv)  # options before or after the key=value pairs
    d = _run_dir(args.run_dir)
    entries = read_pending(d).get("experiments", [])
    state = read_answers(d)
    if args.id == "next":
        entry = next((e for e in entries if e["id"] not in state), None)
        if entry is None:
            _tell_fail(f"no experiment waits for an answer in {d}" + (" (all pending ones are answered)" if entries else ""))
    else:
        try:
            want = int(args.id)
        except ValueError:
            _tell_fail(f"id {args.id!r}: give a number from pgrc-ask, or 'next'")
        entry = next((e for e in entries if e["id"] == want), None)
        if entry is None:
            ids = ", ".join(str(e["id"]) for e in entries) or "none"
            _tell_fail(f"experiment {want} is not pending in {d} (pending: {ids}); an answer is final once its "
                       f"batch was used")
    if args.undo:
        _tell_append(d, {"id": entry["id"], "seed": entry["seed"], "undo": True, "by": "pgrc-tell"}, "some")
        print(f"pgrc-tell: experiment {entry['id']}: answer withdrawn")
        return
    standing = "some" if args.replace else "none"
    if args.failed is not None:
        answer = {"id": entry["id"], "seed": entry["seed"], "failed": args.failed}
    else:
        if not args.values:
            _tell_fail("give the terms or measurements (key=value), or --failed")
        try:
            answer = {"id": entry["id"], "seed": entry["seed"], **terms_from(parse_pairs(args.values), entry["terms"])}
        except ValueError as exc:
            _tell_fail(str(exc))
    answer["by"] = "pgrc-tell"
    terms = answer.get("terms") or {}
    if answer.get("failed") is not None:
        _tell_append(d, answer, standing)
        print(f"pgrc-tell: experiment {entry['id']}: failed; journaled")
        return
    if not answer.get("measurements") and set(terms) == set(entry["terms"]):
        problem = Scorer(None, "").check(entry, answer)  # terms only: no plugin needed
        if problem:
            _tell_fail(f"experiment {entry['id']}: {problem}")
        fitness = sum(float(w) * float(terms[t]) for t, w in entry["terms"].items())
    else:
        from .experiment import Job

        scorer = _tell_scorer(d)
        problem = scorer.check(entry, answer)
        if problem:
            _tell_fail(f"experiment {entry['id']}: {problem}")
        fitness = scorer.outcome(Job(tuple(entry["chain"]), entry["params"], entry["terms"], entry["seed"]),
                                 answer).fitness
    _tell_append(d, answer, standing)
    print(f"pgrc-tell: experiment {entry['id']}: fitness {fitness:.4f}; journaled")


def _tell_append(d: Path, answer: dict[str, Any], standing: str) -> None:
    try:
        append_answer(d, answer, standing)
    except AnswerConflict as exc:
        _tell_fail(str(exc))


def _tell_scorer(d: Path) -> Scorer:
    """A scorer with the run's plugins (measurements are scored by the world's terms)."""
    from .experiment import import_plugins
    from .plugins import load_registry

    cfg = json.loads((d / "run.json").read_text(encoding="utf-8"))["config"]
    registry = load_registry(import_plugins(cfg.get("plugins") or []))
    world = registry.scenario(cfg["scenario"]["name"]).world
    return Scorer(registry, world, float(cfg.get("faults", {}).get("failure_penalty", 0.0)))


def _tell_fail(message: str) -> None:
    print(f"pgrc-tell: error: {message}", file=sys.stderr)
    raise SystemExit(2)
