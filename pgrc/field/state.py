"""What the field page shows and what it does with an answer, from the run's own files.

The page reads what pgrc writes — ``pending.json`` (the batch waiting for scores), ``answers.jsonl``
(every answer), ``evaluations.jsonl`` and ``iterations.jsonl`` (the journal), ``results.json`` — and
writes answers only through ``pgrc.evaluation.answers.append_answer``: under the exclusive lock on
``answers.jsonl``, synced to disk before the page is told "saved", exactly as ``pgrc-tell`` writes them.
"""

from __future__ import annotations

import html
import json
import math
import os
import statistics
import time
from pathlib import Path
from typing import Any

from pgrc.errors import PgrcError
from pgrc.evaluation.answers import (
    ANSWERS,
    PENDING,
    PHASE_FIELDS,
    TERM_SCORE,
    AnswerConflict,
    AnswerError,
    Scorer,
    append_answer,
    check_answer,
    field_info,
    read_answers,
    read_pending,
)
from pgrc.runs import runfiles
from pgrc.runs.journal import read_jsonl

JOURNAL, ITERATIONS, RESULTS = "evaluations.jsonl", "iterations.jsonl", "results.json"
#: answers further apart than this are a break, not the pace (s)
BREAK_S = 600.0
BY = "pgrc-field"


class Refused(PgrcError):
    """An answer the page refuses: ``fields`` maps each form field at fault to its reason (``""``:
    the answer as a whole), as ``pgrc.evaluation.answers.AnswerError`` does."""

    def __init__(self, message: str, fields: dict[str, str] | None = None, status: int = 422) -> None:
        super().__init__(message)
        self.fields, self.status = fields or {"": message}, status


def _lines(path: Path) -> list[dict[str, Any]]:
    """A journal file's records (its chain checked; a torn last line, from a kill, left out); none
    from a journal pgrc would refuse (pgrc-resume says why)."""
    return _or_none(lambda: read_jsonl(path)) or []


def _or_none(read: Any) -> Any:
    """``read()``, or None when the file it reads is not there or not what pgrc writes."""
    try:
        return read()
    except (OSError, ValueError, PgrcError):
        return None


def _pid(path: Path) -> Any:
    got = _or_none(lambda: runfiles.read_json(path, 64 * 1024))
    return got.get("pid") if isinstance(got, dict) else None


def _alive(pid: Any) -> bool:
    try:
        os.kill(int(pid), 0)
    except (OSError, TypeError, ValueError, OverflowError):
        return False
    return True


def _moved(value: float, center: float | None) -> bool:
    return center is not None and not math.isclose(value, center, rel_tol=1e-9, abs_tol=1e-12)


class FieldState:
    """One run's page state. Built once per server: the run's plan (parameter bounds, budgets) and
    its world's terms (measurement units and ranges) come from the run's own config."""

    def __init__(self, run_dir: Path) -> None:
        import dataclasses

        from pgrc.learning.start import StartConfig
        from pgrc.runs.resume import check_resumable, load_config

        self.run_dir = Path(run_dir)
        self.cfg = load_config(self.run_dir)
        # the page needs the run's parameters and budgets, not its start (read again by pgrc-resume)
        self.registry, self.plan = check_resumable(self.run_dir, dataclasses.replace(self.cfg, start=StartConfig()))
        self.scorer = Scorer(self.registry, self.plan.world, float(self.cfg.faults.failure_penalty))
        space = self.plan.space
        self.bounds = {n: (float(space.low[i]), float(space.high[i])) for i, n in enumerate(space.names)}
        self.max_experiments = sum(self.plan.budgets.values()) * int(self.cfg.repeats)
        self._cache: dict[str, tuple[tuple[int, int], Any]] = {}

    # -- reading the run's files ------------------------------------------------------------

    def _read(self, name: str, reader: Any) -> Any:
        """``reader(path)``, again only when the file changed (its mtime and size)."""
        path = self.run_dir / name
        try:
            st = path.stat()
            key = (st.st_mtime_ns, st.st_size)
        except FileNotFoundError:
            key = (0, -1)
        held = self._cache.get(name)
        if held is None or held[0] != key:
            held = (key, reader(path))
            self._cache[name] = held
        return held[1]

    def signature(self) -> tuple[Any, ...]:
        """Changes when anything the page shows may have changed (the live updates poll it)."""
        sig: list[Any] = []
        for name in (PENDING, ANSWERS, JOURNAL, RESULTS, runfiles.LOCK):
            try:
                st = (self.run_dir / name).stat()
                sig.append((st.st_mtime_ns, st.st_size))
            except FileNotFoundError:
                sig.append(None)
        sig.append(self._status()[0])
        return tuple(sig)

    def _pending(self) -> dict[str, Any]:
        return self._read(PENDING, lambda p: _or_none(lambda: read_pending(self.run_dir)) or {"experiments": []})

    def _answers(self) -> dict[int, dict[str, Any]]:
        return self._read(ANSWERS, lambda p: read_answers(self.run_dir))

    def _journal(self) -> list[dict[str, Any]]:
        return self._read(JOURNAL, _lines)

    def _results(self) -> dict[str, Any] | None:
        def read(p: Path) -> dict[str, Any] | None:
            got = _or_none(lambda: runfiles.read_json(p))
            return got if isinstance(got, dict) else None
        return self._read(RESULTS, read)

    def _running(self) -> bool:
        """A pgrc process owns the run: the one holding its lock (``run.lock`` names it), or the one
        that wrote the batch waiting for answers."""
        for pid in (self._read(runfiles.LOCK, _pid), self._pending().get("pid")):
            if _alive(pid):
                return True
        return False

    def _status(self) -> tuple[str, str]:
        """(state, what the page says): waiting | working | finished | stopped."""
        results = self._results()
        if results and results.get("status") in ("ok", "stopped"):
            return "finished", f"the run has finished (status {results['status']})"
        pending = self._pending()
        if not self._running():
            return "stopped", (f"pgrc is not running: answers given here are kept and used when the run goes on "
                               f"(pgrc-resume {self.run_dir})")
        if any(self._standing(e) is None for e in pending.get("experiments", [])):
            return "waiting", "pgrc is waiting for your answers"
        return "working", "pgrc is running (no experiment waits for an answer)"

    def _standing(self, entry: dict[str, Any]) -> dict[str, Any] | None:
        held = self._answers().get(int(entry["id"]))
        return held if held is not None and int(held.get("seed", -1)) == int(entry["seed"]) else None

    # -- what the page shows ------------------------------------------------------------------

    def center(self, entry: dict[str, Any]) -> dict[str, float]:
        """The center of the session the entry belongs to (layer = its chain's length): the last
        center evaluation's point with the optimizer's last step (iterations.jsonl) over it."""
        layer, names = len(entry["chain"]), set(entry.get("strategies") or [])

        def ours(r: dict[str, Any]) -> bool:
            return r.get("layer") == layer and (not names or bool(names & set(r.get("strategies") or [])))

        out: dict[str, float] = {}
        for r in self._journal():
            if ours(r) and r.get("role") == "center":
                out = dict(r.get("params") or {})
        steps = [r for r in self._read(ITERATIONS, _lines) if ours(r)]
        if steps:
            out.update(steps[-1].get("center") or {})
        return out

    @staticmethod
    def _field(key: str, info: dict[str, Any] | None) -> dict[str, Any]:
        """One form field: its key, kind (number | bool | choice), unit, valid values in words, meaning."""
        info = info or {}
        return {"key": key, "kind": info.get("kind") or "number", "unit": info.get("unit") or "",
                "valid": info.get("valid") or "", "meaning": info.get("meaning") or "",
                "choices": info.get("choices") or []}

    def _form(self, e: dict[str, Any]) -> dict[str, Any]:
        """What every experiment of a chain shares: the names of the parameters it reads (each
        experiment's ``values`` are in their order), each term (its score, or the measurements it
        needs) and each role's phase fields."""
        declared = e.get("fields") or {}
        terms = [{"name": t, "weight": w, "score": self._field(t, field_info(TERM_SCORE)),
                  "fields": [self._field(k, declared.get(k)) for k in e["measurements"].get(t) or []]}
                 for t, w in e["terms"].items()]
        phases = [self._field(f"{r}.{k}", field_info(spec)) for r in e.get("roles") or []
                  for k, spec in PHASE_FIELDS.items()]
        return {"params": list(e["params"]), "terms": terms, "phases": phases}

    def _experiment(self, e: dict[str, Any], k: int, n: int, center: dict[str, float]) -> dict[str, Any]:
        standing = self._standing(e)
        shown = None
        if standing is not None:
            shown = {"failed": standing.get("failed"), "by": standing.get("by", ""),
                     "values": {**(standing.get("terms") or {}), **(standing.get("measurements") or {})}}
            if standing.get("failed") is None:
                try:
                    shown["fitness"] = self._fitness(e, standing)
                except Exception:  # an answer the world's terms cannot score now: shown without its fitness
                    shown["fitness"] = None
        return {"id": e["id"], "seed": str(e["seed"]), "place": k, "of": n, "strategies": e.get("strategies") or [],
                "chain": e["chain"], "form": " › ".join(e["chain"]),
                "values": [float(f"{float(v):.6g}") for v in e["params"].values()],  # as the page shows them
                "moved": [j for j, (p, v) in enumerate(e["params"].items()) if _moved(float(v), center.get(p))],
                "answer": shown}

    def _fitness(self, e: dict[str, Any], answer: dict[str, Any]) -> float:
        from pgrc.evaluation.experiment import Job

        return float(self.scorer.outcome(Job(tuple(e["chain"]), e["params"], e["terms"], e["seed"]), answer).fitness)

    def progress(self, pending: list[dict[str, Any]]) -> dict[str, Any]:
        done = sum(len(r.get("experiments") or []) for r in self._journal())
        done += sum(1 for e in pending if self._standing(e) is not None)
        times = sorted(float(a["at"]) for a in self._answers().values() if "at" in a)
        gaps = [b - a for a, b in zip(times, times[1:]) if b - a <= BREAK_S][-20:]
        pace = statistics.median(gaps) if gaps else None
        left = max(self.max_experiments - done, 0)
        return {"scored": done, "max": self.max_experiments, "pace_s": pace,
                "eta_s": pace * left if pace is not None else None}

    def race(self) -> dict[str, Any] | None:
        """The race of the last session that raced: each candidate's evaluations and mean fitness."""
        races = [r for r in self._journal() if r.get("role") == "race"]
        if not races:
            return None
        session = races[-1].get("session")
        rows: dict[str, dict[str, Any]] = {}
        for r in races:
            if r.get("session") != session:
                continue
            key = json.dumps(r.get("params"), sort_keys=True)
            row = rows.setdefault(key, {"candidate": len(rows) + 1, "fitness": []})
            row["fitness"].append(float(r["fitness"]))
        return {"session": session, "candidates": [
            {"candidate": v["candidate"], "evaluations": len(v["fitness"]), "mean": statistics.fmean(v["fitness"])}
            for v in rows.values()]}

    def curve_svg(self) -> str:
        """The learning curve so far: every center evaluation's fitness (dots) and the best so far
        (line) per session, against the evaluation index."""
        series: dict[str, list[tuple[int, float]]] = {}
        for r in self._journal():
            if r.get("role") in ("center", "contiguity") and r.get("index") is not None \
                    and isinstance(r.get("fitness"), (int, float)) and math.isfinite(r["fitness"]):
                series.setdefault(str(r.get("session")), []).append((int(r["index"]), float(r["fitness"])))
        w, h, pad = 600, 240 + 16 * len(series), 36
        h0 = 240  # the plot's own height; the legend below it
        if not series:
            return ('<svg viewBox="0 0 600 120" role="img" aria-label="learning curve" class="curve">'
                    '<text x="300" y="60" text-anchor="middle">no center evaluated yet</text></svg>')
        xs = [x for pts in series.values() for x, _ in pts]
        ys = [y for pts in series.values() for _, y in pts]
        x0, x1 = min(xs), max(max(xs), min(xs) + 1)
        y0, y1 = min(ys), max(ys)
        if y1 - y0 < 1e-9:
            y0, y1 = y0 - 0.5, y1 + 0.5

        def px(x: float) -> float:
            return pad + (x - x0) / (x1 - x0) * (w - 1.5 * pad)

        def py(y: float) -> float:
            return h0 - pad + (y - y0) / (y1 - y0) * (1.5 * pad - h0)

        colors = ["#0b57d0", "#b3261e", "#146c2e", "#7d5260", "#8a4a00", "#4a4458"]
        parts = [f'<svg viewBox="0 0 {w} {h}" role="img" aria-label="learning curve" class="curve">',
                 f'<line x1="{pad}" y1="{h0 - pad}" x2="{w - pad / 2}" y2="{h0 - pad}" class="axis"/>',
                 f'<line x1="{pad}" y1="{pad / 2}" x2="{pad}" y2="{h0 - pad}" class="axis"/>',
                 f'<text x="{pad}" y="{h0 - 14}">{x0}</text>',
                 f'<text x="{w - pad / 2}" y="{h0 - 14}" text-anchor="end">evaluation {x1}</text>',
                 f'<text x="{pad + 6}" y="{pad / 2 + 4}">center fitness (line: best so far)</text>',
                 f'<text x="4" y="{py(y1) + 4:.1f}">{y1:.3g}</text>',
                 f'<text x="4" y="{py(y0) + 4:.1f}">{y0:.3g}</text>']
        for k, (sid, pts) in enumerate(sorted(series.items())):
            color = colors[k % len(colors)]
            best, line = -math.inf, []
            for x, y in pts:
                best = max(best, y)
                line.append(f"{px(x):.1f},{py(best):.1f}")
                parts.append(f'<circle cx="{px(x):.1f}" cy="{py(y):.1f}" r="3" fill="{color}" opacity="0.45"/>')
            parts.append(f'<polyline points="{" ".join(line)}" fill="none" stroke="{color}" stroke-width="2.5"/>')
            parts.append(f'<text x="{pad}" y="{h0 + 16 * k + 4}" fill="{color}">'
                         f'● {html.escape(sid)}: best {best:.3f}</text>')
        parts.append("</svg>")
        return "".join(parts)

    def state(self) -> dict[str, Any]:
        """Everything the page shows, as JSON. What the experiments of a batch share is said once:
        each chain's form and session center (``forms``, ``centers``), the parameters' bounds."""
        pending = list(self._pending().get("experiments", []))
        status, says = self._status()
        forms: dict[str, Any] = {}
        centers: dict[str, dict[str, float]] = {}
        experiments = []
        for k, e in enumerate(pending):
            key = " › ".join(e["chain"])
            if key not in forms:
                forms[key], centers[key] = self._form(e), self.center(e)
            experiments.append(self._experiment(e, k + 1, len(pending), centers[key]))
        names = {p for e in pending for p in e["params"]}
        return {"run": str(self.run_dir), "status": status, "says": says, "at": time.time(),
                "experiments": experiments, "forms": forms, "centers": centers,
                "bounds": {n: b for n, b in self.bounds.items() if n in names},
                "progress": self.progress(pending), "race": self.race(), "curve": self.curve_svg()}

    # -- an answer from the page ----------------------------------------------------------------

    def answer(self, body: dict[str, Any]) -> str:
        """Check one answer from the page and journal it (``append_answer``: under the lock, synced);
        returns what the page says. Refused (nothing written) with the reason and its field."""
        if not isinstance(body, dict):
            raise Refused("the answer must be a JSON object")
        action = body.get("action")
        if action not in ("score", "replace", "failed", "undo"):
            raise Refused(f"action {action!r}: one of score, replace, failed, undo")
        try:
            want, seed = int(body.get("id")), int(body.get("seed"))
        except (TypeError, ValueError):
            raise Refused("the answer names no experiment (id and seed)") from None
        try:
            entries = read_pending(self.run_dir).get("experiments", [])
        except (OSError, ValueError, PgrcError) as exc:
            raise Refused(f"the run's pending experiments cannot be read ({exc})", status=409) from None
        entry = next((e for e in entries if int(e["id"]) == want and int(e["seed"]) == seed), None)
        if entry is None:
            ids = ", ".join(str(e["id"]) for e in entries) or "none"
            raise Refused(f"experiment {want} is not pending (pending: {ids}); an answer is final once its batch was "
                          "used", status=409)
        head = {"id": entry["id"], "seed": entry["seed"]}
        if action == "undo":
            self._append({**head, "undo": True, "by": BY}, "some")
            return f"experiment {want}: answer withdrawn"
        standing = "some" if body.get("replace") or action == "replace" else "none"
        values = body.get("values") or {}
        if not isinstance(values, dict):
            raise Refused("the answer has no values")
        given = {str(k): str(v).strip() for k, v in values.items() if v is not None and str(v).strip() != ""}
        failed = str(body.get("reason") or "").strip() if action == "failed" else None
        try:  # the one check of an answer, as pgrc-tell and the terminal make it
            answer = check_answer(entry, given, failed=failed, scorer=self.scorer)
        except AnswerError as exc:
            raise Refused(str(exc), exc.fields) from None
        answer["by"] = BY
        if failed is not None:
            self._append(answer, standing)
            return f"experiment {want}: failed{f' ({failed})' if failed else ''}; saved"
        fitness = self._fitness(entry, answer)
        self._append(answer, standing)
        return f"experiment {want}: fitness {fitness:.4f}; saved"

    def _append(self, answer: dict[str, Any], standing: str) -> None:
        try:
            append_answer(self.run_dir, answer, standing)
        except AnswerConflict as exc:
            raise Refused(str(exc).replace("withdraw that answer with --undo first, or give --replace",
                                           "undo it first, or replace it"), status=409) from None
