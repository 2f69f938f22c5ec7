"""The answers of a manual run (``evaluator=manual``, docs/robot-in-the-loop.md): parsing and checking
a score, turning it into an ``Outcome`` with the world's own fitness terms (``Scorer``), and the run's
two files — the experiments waiting for a score (``pending.json``) and the journal of every answer
(``answers.jsonl``, appended and synced before an answer is used).

pgrc-ask and pgrc-tell (pgrc/commands/manual.py) and the evaluator (pgrc/evaluation/manual.py) share them.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from pgrc.errors import PgrcError

if TYPE_CHECKING:
    from pgrc.evaluation.experiment import Job, Outcome
    from pgrc.world import Trace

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
        from pgrc.world import Phase, Trace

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
        from pgrc.evaluation.experiment import Outcome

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

    from pgrc.runs import runfiles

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
    from pgrc.runs import runfiles

    runfiles.write_atomic(run_dir / PENDING,
                          json.dumps({"pid": os.getpid(), "since": time.time(), "experiments": entries}, indent=1))


def read_pending(run_dir: Path) -> dict[str, Any]:
    try:
        return json.loads((run_dir / PENDING).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {"experiments": []}
