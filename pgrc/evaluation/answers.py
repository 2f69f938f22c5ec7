"""The answers of a manual run (``evaluator=manual``, docs/robot-in-the-loop.md): checking a score
(``check_answer``: every value against the unit and range its term declares, ``FitnessTerm.measurements``),
turning it into an ``Outcome`` with the world's own fitness terms (``Scorer``), and the run's two
files — the experiments waiting for a score (``pending.json``) and the journal of every answer
(``answers.jsonl``, appended and synced before an answer is used).

pgrc-ask and pgrc-tell (pgrc/commands/manual.py), the evaluator's terminal prompt
(pgrc/evaluation/manual.py) and any other front end share them: an answer is journaled only once
``check_answer`` has accepted it.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from pgrc.errors import PgrcError
from pgrc.options import Spec, fmt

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

#: a fitness term given directly: its score
TERM_SCORE = Spec(meaning="the fitness term's score", low=0.0, high=1.0)
#: the engine's keys of each role's phase, "<role>.<key>"
PHASE_FIELDS = {
    "outcome": Spec(meaning="how the phase ended (fell: it scores 0)", kind="choice", choices=OUTCOMES),
    "duration": Spec(meaning="how long the phase took", low=0.0, high=3600.0, unit="s"),
}


class AnswerError(PgrcError):
    """An answer refused by ``check_answer``: ``fields`` maps each key at fault (a measurement, a
    term, ``failed``, or ``""`` for the answer as a whole) to its one-line reason; the message is
    their reasons on one line."""

    def __init__(self, fields: dict[str, str]) -> None:
        self.fields = dict(fields)
        super().__init__("; ".join(self.fields.values()))


def field_info(spec: Spec) -> dict[str, Any]:
    """A key's ``Spec`` as JSON for pending.json and pgrc-ask: ``kind``, ``unit``, ``meaning``,
    ``valid`` (in words), and its bounds or choices (``field_spec`` reads it back)."""
    info: dict[str, Any] = {"kind": spec.kind, "unit": spec.unit, "meaning": spec.meaning, "valid": _valid(spec)}
    if spec.kind == "number":
        info.update(low=spec.low, high=spec.high, low_open=spec.low_open, high_open=spec.high_open)
    elif spec.kind == "choice":
        info["choices"] = list(spec.choices or ())
    return info


def field_spec(info: dict[str, Any]) -> Spec:
    """The ``Spec`` written by ``field_info``."""
    keys = ("kind", "unit", "meaning", "low", "high", "low_open", "high_open")
    spec = {k: info[k] for k in keys if info.get(k) is not None}
    if info.get("choices") is not None:
        spec["choices"] = tuple(info["choices"])
    return Spec(**spec)


def _valid(spec: Spec) -> str:
    words = spec.phrase("valid")[len("valid: "):] if spec.kind != "choice" else f"one of {spec.range()}"
    return f"{words} {spec.unit}" if spec.unit and spec.kind == "number" else words


def parse_value(key: str, text: str, spec: Spec | None = None) -> Any:
    """A measurement value from its text: as ``spec`` says (a number, true/false, a choice), or
    without one a number, true/false/yes/no, or an outcome for ``<role>.outcome``."""
    low = text.strip().lower()
    if spec is not None and spec.kind == "choice" or spec is None and key.endswith(".outcome"):
        choices = spec.choices if spec is not None else OUTCOMES
        if text.strip() not in choices:
            raise ValueError(f"{key}={text.strip()} is invalid; valid: one of {', '.join(choices)}")
        return text.strip()
    if low in ("true", "yes", "y"):
        value: Any = True
    elif low in ("false", "no", "n"):
        value = False
    else:
        try:
            value = float(text)
        except ValueError:
            what = _valid(spec) if spec is not None else "a number or true/false"
            raise ValueError(f"{key}={text.strip()} is not a number; valid: {what}") from None
    _check_value(key, value, spec, text.strip())
    return value


def _check_value(key: str, value: Any, spec: Spec | None, text: str | None = None) -> None:
    """``ValueError`` naming ``key``, the value as given (``text``) and what is valid, unless ``spec``
    (None: any finite number or true/false) accepts ``value``."""
    shown = f"{key}={text if text is not None else _show(value)}"
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if spec is None:
        if not number or math.isfinite(value):
            return
        raise ValueError(f"{shown} is not finite; valid: a finite number or true/false")
    if spec.accepts(value):
        return
    about = f" ({spec.meaning})" if spec.meaning else ""
    if spec.kind == "number" and number and math.isfinite(value):
        raise ValueError(f"{shown} is outside {_valid(spec).removeprefix('a number in ')}{about}")
    if spec.kind == "number" and number:
        raise ValueError(f"{shown} is not finite; valid: {_valid(spec)}{about}")
    raise ValueError(f"{shown} is invalid; valid: {_valid(spec)}{about}")


def _show(value: Any) -> str:
    return value if isinstance(value, str) else fmt(value)


def parse_pairs(words: Sequence[str]) -> dict[str, Any]:
    """``key=value`` words as a mapping (values parsed without a spec; a repeated key refused)."""
    out = {}
    for k, v in _pairs(words).items():
        out[k] = parse_value(k, v)
    return out


def _pairs(given: Any) -> dict[str, Any]:
    """``given`` (``key=value`` words, (key, value) pairs or a mapping) as a dict; ``ValueError``
    for a word without ``=``, an empty key, and a key given twice."""
    if isinstance(given, Mapping):
        items = list(given.items())
    else:
        items = []
        for w in given:
            if isinstance(w, str):
                if "=" not in w:
                    raise ValueError(f"{w!r}: give key=value (e.g. kick=0.6)")
                k, v = w.split("=", 1)
                items.append((k.strip(), v.strip()))
            else:
                k, v = w
                items.append((str(k).strip(), v))
    out: dict[str, Any] = {}
    for k, v in items:
        if not k:
            raise ValueError(f"={v}: a value without its key; give key=value (e.g. kick=0.6)")
        if k in out:
            raise ValueError(f"{k} is given twice ({k}={_show(out[k])}, {k}={_show(v)}); give each key once")
        out[k] = v
    return out


def fields_of(entry: dict[str, Any]) -> dict[str, Spec | None]:
    """Every key an answer to ``entry`` (a pending experiment, as pgrc-ask lists it) may give, with
    its ``Spec`` (None: a measurement its term does not declare): its terms, their measurements and
    each role's ``<role>.outcome`` and ``<role>.duration``."""
    declared = entry.get("fields") or {}
    out: dict[str, Spec | None] = {t: TERM_SCORE for t in entry["terms"]}
    for t in entry["terms"]:
        for k in entry.get("measurements", {}).get(t, []):
            out.setdefault(k, None)
    for k, info in declared.items():
        out[k] = field_spec(info) if isinstance(info, dict) else None
    for r in entry.get("roles", []):
        for k, spec in PHASE_FIELDS.items():
            out[f"{r}.{k}"] = spec
    return out


def check_answer(entry: dict[str, Any], given: Any = (), *, failed: str | None = None,
                 scorer: Scorer | None = None) -> dict[str, Any]:
    """The answer to the pending experiment ``entry`` (as pgrc-ask lists it, with its ``fields``),
    checked: what pgrc-tell, the terminal prompt and any other front end give before anything is
    written.

    ``given`` is what was typed: ``key=value`` words, (key, text) pairs, or a mapping key → text
    (or → an already typed value, as answers.jsonl holds it). ``failed`` (a reason, possibly
    empty) marks the experiment failed and takes no values. Returns the answer to journal,
    ``{"id", "seed", "terms", "measurements"}`` or ``{"id", "seed", "failed"}``. Refuses, as an
    ``AnswerError`` with one one-line reason per key at fault (``AnswerError.fields``): a word
    without ``=``, a key given twice, an unknown key (naming the valid ones), a value that is not
    a number or true/false as its key needs, NaN, ±inf, a value outside its key's declared range
    (with its unit), a term neither given nor computable from its measurements, a score with
    ``failed``, and — with a ``scorer`` (the run's plugins) — a term that cannot score the given
    measurements or scores them outside [0, 1]."""
    base = {"id": entry.get("id"), "seed": entry.get("seed")}
    try:
        pairs = _pairs(given)
    except ValueError as exc:
        raise AnswerError({"": str(exc)}) from None
    if failed is not None:
        if pairs:
            raise AnswerError({"failed": f"a failed experiment takes a reason only, no scores (it counts with the "
                                         f"failure penalty); drop {', '.join(pairs)} or the failure"})
        return {**base, "failed": str(failed)}
    if not pairs:
        raise AnswerError({"": "give the terms or the measurements they need (key=value), or mark it failed"})
    specs = fields_of(entry)
    problems: dict[str, str] = {}
    values: dict[str, Any] = {}
    for k, raw in pairs.items():
        if k not in specs:
            problems[k] = f"unknown key {k!r}; this experiment takes {', '.join(sorted(specs))}"
            continue
        try:
            if isinstance(raw, str):
                values[k] = parse_value(k, raw, specs[k])
            else:
                _check_value(k, raw, specs[k])
                values[k] = raw
        except ValueError as exc:
            problems[k] = str(exc)
    terms = entry["terms"]
    for t in terms:
        if t not in pairs:
            missing = [k for k in entry.get("measurements", {}).get(t, []) if k not in pairs]
            if missing:
                problems[t] = f"term {t!r}: give {t}=<0..1> or its measurements; missing {', '.join(missing)}"
    answer = {**base, **terms_from(values, terms)}
    if not problems and scorer is not None and scorer.registry is not None:
        problems.update(scorer.unscorable(entry, answer))
    if problems:
        raise AnswerError(problems)
    return answer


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

    def fields(self, terms: Sequence[str], chain: Sequence[str]) -> dict[str, dict[str, Any]]:
        """``field_info`` of every measurement the ``terms`` declare (``FitnessTerm.measurements``)
        and of each role's phase keys: what a pending experiment's ``fields`` list."""
        from pgrc.errors import PluginError

        out: dict[str, dict[str, Any]] = {t: field_info(TERM_SCORE) for t in terms}
        for t in terms:
            declared = getattr(self.registry.term(t, self.world), "measurements", None) or {}
            for k, spec in dict(declared).items():
                if not isinstance(spec, Spec):
                    raise PluginError(f"fitness term '{t}': measurements[{k!r}] is {spec!r}; declare it with "
                                      "pgrc.options.measurement(unit, meaning, low=..., high=...)")
                out.setdefault(k, field_info(spec))
        for _, role, _ in self.roles(chain):
            for k, spec in PHASE_FIELDS.items():
                out[f"{role}.{k}"] = field_info(spec)
        return out

    def unscorable(self, entry: dict[str, Any], answer: dict[str, Any]) -> dict[str, str]:
        """The terms of ``entry`` that ``answer``'s measurements do not score: the term raised, or
        gave a value that is not a number in [0, 1] (term → one-line reason)."""
        from pgrc.errors import one_line

        given = answer.get("terms") or {}
        trace = self.trace(entry["chain"], dict(answer.get("measurements") or {}))
        out = {}
        for t in entry["terms"]:
            if t in given:
                continue
            try:
                value = float(self.registry.term(t, self.world)().score(trace))
            except Exception as exc:  # a term's own arithmetic on what it was given
                out[t] = f"term {t!r} cannot score these measurements ({one_line(exc)}); check their values"
                continue
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                out[t] = f"term {t!r} scores these measurements {value:g}, outside [0, 1]; check their values"
        return out

    def check(self, entry: dict[str, Any], answer: dict[str, Any]) -> str:
        """'' if ``answer`` (as answers.jsonl holds it) scores every term of ``entry`` with valid
        values (``check_answer``); else why not, in one line."""
        given = {**(answer.get("terms") or {}), **(answer.get("measurements") or {})}
        try:
            check_answer(entry, given, failed=answer.get("failed"), scorer=self)
        except AnswerError as exc:
            return str(exc)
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
        from pgrc.runs import runfiles

        raw = runfiles.read_bytes(run_dir / ANSWERS, limit=None)  # a regular file only (a FIFO never waited on)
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
        from pgrc.runs import runfiles

        return runfiles.read_json(run_dir / PENDING)  # a regular file only, bounded (RunDirError: one line)
    except FileNotFoundError:
        return {"experiments": []}
