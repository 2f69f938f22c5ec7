"""The journal sink: ``evaluations.jsonl``, ``iterations.jsonl``, ``results.json``, ``scene.xml``.

Lines are appended and flushed as evaluations finish, so nothing already evaluated is lost when a
run stops (a kill -9 can leave at most one torn last line). The record fields are ``pgrc.records``;
the README lists them.

Resuming (docs/resume.md): the files are cut after their last whole line and opened for appending;
the replayed records the files already hold (evaluation index below the journal's length, the
first iterations) are not written again.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from .sinks import RunInfo, Sink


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


class JournalSink(Sink):
    """:param resume: continue the files of an earlier part of the run instead of starting them.
    :param provenance: written into ``results.json`` under ``provenance``."""

    def __init__(self, run_dir: str | Path, resume: bool = False, provenance: dict[str, Any] | None = None) -> None:
        self.run_dir = Path(run_dir)
        self.resume = resume
        self.provenance = provenance
        self._evals = None
        self._iters = None
        self._held_evals = 0  # records the files already hold (resume)
        self._held_iters = 0
        self._held: dict[str, list[bytes]] = {}  # their lines, to check the replay against
        self._warned: set[str] = set()

    def open(self, info: RunInfo) -> None:
        from .resume import truncate_to_prefix

        self.run_dir.mkdir(parents=True, exist_ok=True)
        ev, it = self.run_dir / "evaluations.jsonl", self.run_dir / "iterations.jsonl"
        if self.resume:
            self._held_evals, self._held_iters = truncate_to_prefix(ev), truncate_to_prefix(it)
            self._held = {"evaluations.jsonl": ev.read_bytes().splitlines(), "iterations.jsonl": it.read_bytes().splitlines()}
            self._iter_seen = 0
        mode = "a" if self.resume else "w"
        self._evals = open(ev, mode, encoding="utf-8")
        self._iters = open(it, mode, encoding="utf-8")
        xml = info.scenario.scene_xml()
        if xml:
            (self.run_dir / "scene.xml").write_text(xml, encoding="utf-8")

    def evaluation(self, record: dict[str, Any], traces: list) -> None:
        if record.get("role") == "final":
            return  # re-evaluations go to results.json, not the learning journal
        if record.get("index") is not None and record["index"] < self._held_evals:
            self._check("evaluations.jsonl", record["index"], record)
            return  # replayed: the file has it
        self._evals.write(dumps(record) + "\n")
        self._evals.flush()

    def iteration(self, record: dict[str, Any]) -> None:
        if self._held_iters > 0:
            self._held_iters -= 1
            self._check("iterations.jsonl", self._iter_seen, record)
            self._iter_seen += 1
            return
        self._iters.write(dumps(record) + "\n")
        self._iters.flush()

    def _check(self, name: str, n: int, record: dict[str, Any]) -> None:
        """A replayed record should be the file's line; say once per file if it is not (the code
        changed between the parts of the run: their versions are in run.json's resumes)."""
        held = self._held.get(name, [])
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
        tmp = self.run_dir / "results.json.tmp"
        tmp.write_text(json.dumps(_clean(results), indent=2, allow_nan=False), encoding="utf-8")
        tmp.replace(self.run_dir / "results.json")


def read_jsonl(path: str | Path) -> list[dict[str, Any]]:
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]
