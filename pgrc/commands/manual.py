"""pgrc-ask and pgrc-tell: a manual run's pending experiments, and one answer, from anywhere
(``evaluator.ask=bridge``, docs/robot-in-the-loop.md). They import no numpy: a bridge calls them
once per experiment."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Sequence

from pgrc.errors import PgrcError
from pgrc.commands import OneLineParser
from pgrc.evaluation.answers import (
    AnswerConflict,
    AnswerError,
    Scorer,
    append_answer,
    check_answer,
    fields_of,
    read_answers,
    read_pending,
)


def _run_dir(text: str, prog: str) -> Path:
    d = Path(text)
    if not (d / "run.json").exists():
        print(f"{prog}: error: {d} holds no pgrc run (no run.json)", file=sys.stderr)
        raise SystemExit(2)
    return d


def ask_main(argv: Sequence[str] | None = None) -> None:
    """``pgrc-ask RUN_DIR``: the experiments waiting for a score, as JSON."""
    ap = OneLineParser(prog="pgrc-ask", description="Print the experiments of a manual run that wait "
                                 "for a score, as a JSON list (id, seed, strategies, chain, params in raw units, "
                                 "terms and their weights, the measurements each term needs).")
    ap.add_argument("run_dir")
    ap.add_argument("--unanswered", action="store_true", help="only those with no standing answer yet")
    args = ap.parse_args(argv)
    d = _run_dir(args.run_dir, "pgrc-ask")
    try:
        entries = read_pending(d).get("experiments", [])
        state = read_answers(d) if args.unanswered else {}
    except PgrcError as exc:  # a FIFO, a device or a link where a run file should be (pgrc.runs.runfiles)
        print(f"pgrc-ask: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    if args.unanswered:
        entries = [e for e in entries if e["id"] not in state or int(state[e["id"]].get("seed", -1)) != e["seed"]]
    print(json.dumps(entries, indent=1))


def tell_main(argv: Sequence[str] | None = None) -> None:
    """``pgrc-tell RUN_DIR ID key=value ...``: score one pending experiment."""
    ap = OneLineParser(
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
    d = _run_dir(args.run_dir, "pgrc-tell")
    try:
        entries = read_pending(d).get("experiments", [])
        state = read_answers(d)
    except PgrcError as exc:  # a FIFO, a device or a link where a run file should be (pgrc.runs.runfiles)
        _tell_fail(str(exc))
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
    if args.failed is None and not args.values:
        _tell_fail("give the terms or measurements (key=value), or --failed")
    if args.failed and args.failed.split("=", 1)[0].strip() in fields_of(entry):
        _tell_fail(f"experiment {entry['id']}: --failed {args.failed!r}: a failed experiment takes a reason only, "
                   "no scores; give the scores without --failed, or a reason that is not key=value")
    keys = {w.split("=", 1)[0].strip() for w in args.values}
    # measurements are scored by the world's terms: the run's plugins are loaded for them only
    scorer = _tell_scorer(d) if args.failed is None and not keys <= set(entry["terms"]) else None
    try:
        answer = check_answer(entry, args.values, failed=args.failed, scorer=scorer)
    except AnswerError as exc:
        _tell_fail(f"experiment {entry['id']}: {exc}")
    answer["by"] = "pgrc-tell"
    if answer.get("failed") is not None:
        _tell_append(d, answer, standing)
        print(f"pgrc-tell: experiment {entry['id']}: failed; journaled")
        return
    if scorer is None:  # terms only: no plugin needed
        terms = answer["terms"]
        fitness = sum(float(w) * float(terms[t]) for t, w in entry["terms"].items())
    else:
        from pgrc.evaluation.experiment import Job

        fitness = scorer.outcome(Job(tuple(entry["chain"]), entry["params"], entry["terms"], entry["seed"]),
                                 answer).fitness
    _tell_append(d, answer, standing)
    print(f"pgrc-tell: experiment {entry['id']}: fitness {fitness:.4f}; journaled")


def _tell_append(d: Path, answer: dict[str, Any], standing: str) -> None:
    try:
        append_answer(d, answer, standing)
    except (AnswerConflict, PgrcError) as exc:  # PgrcError: answers.jsonl is a link (pgrc.runs.runfiles)
        _tell_fail(str(exc))


def _tell_scorer(d: Path) -> Scorer:
    """A scorer with the run's plugins (measurements are scored by the world's terms)."""
    from pgrc.evaluation.experiment import import_plugins
    from pgrc.plugins import load_registry

    cfg = json.loads((d / "run.json").read_text(encoding="utf-8"))["config"]
    registry = load_registry(import_plugins(cfg.get("plugins") or []))
    world = registry.scenario(cfg["scenario"]["name"]).world
    return Scorer(registry, world, float(cfg.get("faults", {}).get("failure_penalty", 0.0)))


def _tell_fail(message: str) -> None:
    print(f"pgrc-tell: error: {message}", file=sys.stderr)
    raise SystemExit(2)
