"""The journal sink: ``evaluations.jsonl``, ``iterations.jsonl``, ``results.json``, ``scene.xml``.

Lines are appended and flushed as evaluations finish, so nothing already evaluated is lost when a
run stops. The record fields are ``pgrc.records``; the README lists them.
"""

from __future__ import annotations

import json
import math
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
    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir)
        self._evals = None
        self._iters = None

    def open(self, info: RunInfo) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self._evals = open(self.run_dir / "evaluations.jsonl", "w", encoding="utf-8")
        self._iters = open(self.run_dir / "iterations.jsonl", "w", encoding="utf-8")
        xml = info.scenario.scene_xml()
        if xml:
            (self.run_dir / "scene.xml").write_text(xml, encoding="utf-8")

    def evaluation(self, record: dict[str, Any], traces: list) -> None:
        if record.get("role") == "final":
            return  # re-evaluations go to results.json, not the learning journal
        self._evals.write(dumps(record) + "\n")
        self._evals.flush()

    def iteration(self, record: dict[str, Any]) -> None:
        self._iters.write(dumps(record) + "\n")
        self._iters.flush()

    def close(self, results: dict[str, Any]) -> None:
        for f in (self._evals, self._iters):
            if f is not None:
                f.close()
        tmp = self.run_dir / "results.json.tmp"
        tmp.write_text(json.dumps(_clean(results), indent=2, allow_nan=False), encoding="utf-8")
        tmp.replace(self.run_dir / "results.json")


def read_jsonl(path: str | Path) -> list[dict[str, Any]]:
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]
