"""The journal sink: ``evaluations.jsonl``, ``iterations.jsonl``, ``results.json``, ``scene.xml``.

Lines are appended and flushed as evaluations finish, so nothing already evaluated is lost when a
run stops (a kill -9 can leave at most one torn last line). The record fields are ``pgrc.runs.records``;
the README lists them.

Resuming (docs/resume.md): the files are cut after their last whole line and opened for appending;
the replayed records the files already hold (evaluation index below the journal's length, the
first iterations) are not written again.

Every line ends with ``"chain": DIGEST``, the SHA-256 of the previous line's digest and the line's
own record, starting from the file's name; ``results.json`` holds each file's line count and last
digest under ``journal``. A line edited, removed, reordered or moved between files breaks the chain
from there on, and every reader (``read_chain``: pgrc-resume, pgrc-compare, start.from, the
experiments) refuses the file in one line naming the first bad line. The chain has no secret: it
shows an edit, not who made it, and someone who recomputes every digest can forge a whole file.

``results.json`` carries ``"digest"``: the SHA-256 of the rest of its content (written canonically:
sorted keys, no spaces), which includes the journal files' ends, so it is tied to their chains.
``verify_run`` checks it with the chains (pgrc-compare, pgrc-replay, start.from, pgrc-resume of a
finished run): an edited fitness is refused. It has no secret either.
Files are written through ``pgrc.runs.runfiles`` (never through a link) and read through it too
(regular files only, bounded).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
from pathlib import Path
from typing import Any

from pgrc.errors import PgrcError
from pgrc.runs import runfiles
from pgrc.runs.sinks import RunInfo, Sink

#: the key of each journal line's digest; it is always the line's last key
CHAIN = "chain"
_CHAINED = re.compile(rb', "chain": "([0-9a-f]{64})"\}$')


def _clean(obj: Any) -> Any:
    """JSON has no NaN/inf: write them as null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def dumps(obj: Any) -> str:
    return json.dumps(_clean(obj), allow_nan=False)


class JournalError(PgrcError):
    """A journal file whose digest chain is broken: edited, cut in the middle, reordered."""


def genesis(name: str) -> str:
    """The digest a journal file's chain starts from: its own name, so lines cannot change files."""
    return hashlib.sha256(f"pgrc journal {name}".encode()).hexdigest()


def chained(record: dict[str, Any], previous: str) -> tuple[str, str]:
    """The journal line of ``record`` (without its newline) after a line whose digest is
    ``previous``, and the line's own digest."""
    body = dumps(record)
    if not (body.startswith("{") and body.endswith("}")) or body == "{}":
        raise ValueError(f"a journal record must be a non-empty object, not {body[:40]}")
    digest = hashlib.sha256(previous.encode() + body.encode("utf-8")).hexdigest()
    return f'{body[:-1]}, "{CHAIN}": "{digest}"}}', digest


#: the key of results.json's own digest
DIGEST = "digest"


def results_digest(results: dict[str, Any]) -> str:
    """The digest of results.json's content (every key but ``digest``), over its canonical JSON."""
    body = {k: v for k, v in results.items() if k != DIGEST}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=True)
    return hashlib.sha256(b"pgrc results " + text.encode()).hexdigest()


def sealed(results: dict[str, Any]) -> dict[str, Any]:
    """``results`` as results.json holds it: as JSON reads it back, with its ``digest``."""
    data = json.loads(json.dumps(_clean({k: v for k, v in results.items() if k != DIGEST}), allow_nan=False))
    data[DIGEST] = results_digest(data)
    return data


def verify_results(results: Any, path: str | Path) -> None:
    """Refuse a results.json whose content does not match its digest (edited after the run wrote
    it), or that has lost its digest while it names the journal it ends (``journal``)."""
    if not isinstance(results, dict):
        return  # the readers say what a results.json must be
    held = results.get(DIGEST)
    if held is None:
        if "journal" in results:
            raise JournalError(f"{path} carries no digest; pgrc reads no edited results: use the run as it was "
                               f"written, or start a fresh run")
        return
    try:
        ok = held == results_digest(results)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise JournalError(f"{path} does not match its digest (it was edited after the run wrote it); pgrc reads no "
                           f"edited results: use the run as it was written, or start a fresh run")


def read_chain(path: str | Path) -> tuple[list[dict[str, Any]], int, str]:
    """The records of a journal file (without their digests), the bytes they take, and the last
    digest. A last line without its newline is a torn write (kill -9, a full disk) and is left
    out; any other line that is not the chain's next link is refused (``JournalError``)."""
    path = Path(path)
    previous = genesis(path.name)
    if not path.exists():
        return [], 0, previous
    records: list[dict[str, Any]] = []
    size = 0
    with runfiles.open_lines(path) as f:
        for number, raw in enumerate(f, 1):
            if not raw.endswith(b"\n"):
                break  # torn: the run stopped while writing it
            m = _CHAINED.search(raw[:-1])
            body = raw[:m.start()] + b"}" if m else b""
            if m is None or hashlib.sha256(previous.encode() + body).hexdigest() != m.group(1).decode():
                why = ("carries no digest" if m is None else
                       "does not match its digest (the line, or one before it, was edited, removed or reordered)")
                raise JournalError(f"{path} line {number} {why}; pgrc reads no edited journal: use the run as it "
                                   f"was written, or start a fresh run")
            try:
                record = runfiles.loads(body, f"{path} line {number}")
            except ValueError:  # unreachable for lines pgrc wrote: the digest covers the text
                raise JournalError(f"{path} line {number} is not a JSON record") from None
            records.append(record)
            previous = m.group(1).decode()
            size += len(raw)
    return records, size, previous


class JournalSink(Sink):
    """evaluations.jsonl, iterations.jsonl and results.json, each line chained to the one before (required).

    :param resume: continue the files of an earlier part of the run instead of starting them.
    :param provenance: written into ``results.json`` under ``provenance``."""

    required = True  # a run whose journal fails stops at once (pgrc.runs.sinks.Sink.required)

    @classmethod
    def from_run(cls, state: Any) -> dict[str, Any]:
        """Its resume mode (append to the run's files) and the provenance results.json records."""
        return {"resume": state.resume, "provenance": state.results_provenance()}

    def __init__(self, run_dir: str | Path, resume: bool = False, provenance: dict[str, Any] | None = None) -> None:
        self.run_dir = Path(run_dir)
        self.resume = resume
        self.provenance = provenance
        self._evals = None
        self._iters = None
        self._chain: dict[str, str] = {}  # each file's last digest
        self._lines: dict[str, int] = {}  # each file's lines
        self._held_evals = 0  # records the files already hold (resume)
        self._held_iters = 0
        self._held: dict[str, list[bytes]] = {}  # their lines, to check the replay against
        self._warned: set[str] = set()

    def open(self, info: RunInfo) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        ev, it = self.run_dir / "evaluations.jsonl", self.run_dir / "iterations.jsonl"
        self._chain = {ev.name: genesis(ev.name), it.name: genesis(it.name)}
        self._lines = {ev.name: 0, it.name: 0}
        if self.resume:
            runfiles.check_run_dir(self.run_dir)
            for path in (ev, it):
                records, size, last = read_chain(path)
                if path.exists() and path.stat().st_size != size:
                    runfiles.truncate(path, size)  # a torn last line
                self._held[path.name] = [dumps(r).encode() for r in records]
                self._chain[path.name], self._lines[path.name] = last, len(records)
            self._held_evals, self._held_iters = self._lines[ev.name], self._lines[it.name]
            self._iter_seen = 0
        mode = "a" if self.resume else "w"
        self._evals = runfiles.open_text(ev, mode)
        self._iters = runfiles.open_text(it, mode)
        xml = info.scenario.scene_xml()
        if xml:
            runfiles.write_atomic(self.run_dir / "scene.xml", xml)

    def _write(self, f: Any, name: str, record: dict[str, Any]) -> None:
        """One whole line or none: a write that fails (a full disk) is cut back, so the file
        still ends after its last whole record, and the error stops the run (``required``)."""
        line, digest = chained(record, self._chain[name])
        data, fd = memoryview((line + "\n").encode("utf-8")), f.fileno()
        end = os.lseek(fd, 0, os.SEEK_END)
        try:
            while data:
                data = data[os.write(fd, data):]
        except OSError:
            os.ftruncate(fd, end)
            raise
        self._chain[name] = digest
        self._lines[name] += 1

    def evaluation(self, record: dict[str, Any], traces: list) -> None:
        if record.get("role") == "final":
            return  # re-evaluations go to results.json, not the learning journal
        if record.get("index") is not None and record["index"] < self._held_evals:
            self._check("evaluations.jsonl", record["index"], record)
            return  # replayed: the file has it
        self._write(self._evals, "evaluations.jsonl", record)

    def iteration(self, record: dict[str, Any]) -> None:
        if self._held_iters > 0:
            self._held_iters -= 1
            self._check("iterations.jsonl", self._iter_seen, record)
            self._iter_seen += 1
            return
        self._write(self._iters, "iterations.jsonl", record)

    def _check(self, name: str, n: int, record: dict[str, Any]) -> None:
        """A replayed record should be the file's line; say once per file if it is not (the code
        changed between the parts of the run: their versions are in run.json's resumes)."""
        held = self._held.get(name, [])
        record = {k: v for k, v in record.items() if k != "replayed"}  # the learner's mark for the other sinks
        if name in self._warned or n >= len(held) or held[n] == dumps(record).encode():
            return
        self._warned.add(name)
        print(f"pgrc: warning: {name} line {n + 1} differs from its replay (the code changed since that part of "
              f"the run was written; see provenance.resumes in run.json); the file keeps the first part's line",
              file=sys.stderr, flush=True)

    def close(self, results: dict[str, Any]) -> None:
        for f in (self._evals, self._iters):
            if f is not None:
                f.close()
        if self.provenance is not None:
            results["provenance"] = self.provenance
        if self._evals is not None:
            results["journal"] = {name: {"lines": self._lines[name], "digest": self._chain[name]}
                                  for name in ("evaluations.jsonl", "iterations.jsonl")}
        data = sealed(results)
        results[DIGEST] = data[DIGEST]
        runfiles.write_atomic(self.run_dir / "results.json", json.dumps(data, indent=2, allow_nan=False))


def verify_run(run_dir: str | Path, results: Any = None) -> None:
    """Refuse a run whose ``results.json`` (``results``, read from it if absent) does not match its
    digest (``verify_results``), whose journal files are edited (``read_chain``), or do not end
    where results.json says they ended."""
    run_dir = Path(run_dir)
    if results is None and os.path.lexists(run_dir / "results.json"):
        try:
            results = runfiles.read_json(run_dir / "results.json")
        except (ValueError, FileNotFoundError):
            results = None
    verify_results(results, run_dir / "results.json")
    held = results.get("journal") if isinstance(results, dict) else None
    for name in ("evaluations.jsonl", "iterations.jsonl"):
        records, _, digest = read_chain(run_dir / name)
        end = held.get(name) if isinstance(held, dict) else None
        if isinstance(end, dict) and (end.get("lines") != len(records) or end.get("digest") != digest):
            raise JournalError(f"{run_dir / name}: {len(records)} lines, but results.json says the run wrote "
                               f"{end.get('lines')} (lines were removed, added or changed after it ended); pgrc "
                               f"reads no edited journal")


def read_jsonl(path: str | Path) -> list[dict[str, Any]]:
    """A journal file's records, its chain checked (``read_chain``; a torn last line left out)."""
    return read_chain(path)[0]
