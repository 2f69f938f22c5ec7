"""Every option of every plugin, and the engine's keys, given bad values: is each refused in one line?

    python experiments/bad_values.py                      # every key, every class of bad value
    python experiments/bad_values.py --keys 'algorithm.*' --show accepted
    python experiments/bad_values.py --smoke              # a few keys: seconds
    python experiments/bad_values.py --recheck OLD.txt    # only the cases an earlier run printed

For each key the study lists (each option of each installed optimizer, evaluator, scenario and
sink, as ``pgrc-plugins --options`` lists them, and the engine's keys of the README's table), it
composes ``pgrc KEY=VALUE`` with the plugin selected (``algorithm=NAME ...``) for each class of bad
value its kind admits — a wrong type, NaN, ±inf, empty, null, zero, negative, huge (1e300), tiny
(1e-300), fractional for an integer — through the ``pgrc`` command's own precheck, in this
process, with a run directory that does not exist. A case is

* ``refused``: exit code 2, one line on stderr naming the key, no traceback, no run directory;
* ``accepted``: the precheck let it through; ``valid`` if the key declares bounds that hold it
  (e.g. 0 where [0, 1] is valid), ``extreme`` if those bounds hold it but it is 1e±300 or 1e18
  (worth a look: a step of 1e-300 is declared valid and is nonsense), else ``review``: a value
  that gets through without a declaration saying it may (a human decides whether it is nonsense);
* ``unclean``: anything else (a traceback, several lines, another exit code, a directory written).

Printed: one line per case that is not refused (or every case with ``--show all``), then the
counts per outcome. Exit status 1 when a case is unclean.
"""

from __future__ import annotations

import argparse
import contextlib
import fnmatch
import io
import math
import sys
import tempfile
from pathlib import Path

from pgrc.commands.bench import Study

STUDY = Study(doc="Every plugin option and engine key given bad values (type, NaN, inf, empty, range): refused "
                  "in one line?", smoke=["--smoke"], expect="unclean 0")

BASE = ["scenario=synthetic", "evaluator=serial", "rerun=off", "progress=false"]

#: the bad values tried for each kind of key
NUMBER = ["abc", "nan", "inf", "-inf", "''", "null", "true", "0", "-1", "1e300", "-1e300", "1e-300"]
INTEGER = ["abc", "nan", "inf", "''", "null", "true", "1.5", "0", "-1", "1e18"]
BOOL = ["abc", "0", "1", "''", "null", "2.5"]
CHOICE = ["abc", "''", "null", "1", "true"]
#: values a declaration may admit that are still worth a look (a step of 1e-300, a tolerance of 1e300)
EXTREME = ("1e300", "-1e300", "1e-300", "1e18")
TEXT = ["''", "null", "1", "[1,2]"]

#: the engine's keys (README's key table) and their kinds
ENGINE = {
    "seed": "integer", "repeats": "integer", "budget.factor": "number", "final.repeats": "integer",
    "final.candidates": "integer", "final.start": "bool", "selection.rule": "choice",
    "selection.confidence": "number", "selection.candidates": "integer", "selection.evaluations": "integer",
    "selection.max_share": "number", "selection.budget": "integer", "selection.screen": "integer",
    "selection.handover": "bool", "selection.handover_evaluations": "integer", "selection.race": "choice",
    "selection.incumbent": "choice", "selection.reuse": "bool", "common_random_numbers": "bool",
    "progress": "bool", "faults.failure_penalty": "number", "faults.max_failure_rate": "number",
    "faults.min_experiments": "integer", "fitness.weights.approach": "number",
}


def keys() -> list[tuple[str, list[str], str, object]]:
    """(key, the overrides that select its plugin, kind, Spec or None) of every key to try."""
    from pgrc.config import FaultConfig, FinalConfig, SelectionConfig, BudgetConfig
    from pgrc.options import options_of, sink_group, spec_of
    from pgrc.plugins import load_registry

    registry = load_registry([])
    out = []
    sections = {"budget": BudgetConfig, "final": FinalConfig, "selection": SelectionConfig, "faults": FaultConfig}
    for key, kind in ENGINE.items():
        head, _, name = key.partition(".")
        spec = spec_of(sections[head], name) if head in sections else None
        out.append((key, [], kind, spec))
    plugins = [("algorithm", registry.optimizers), ("evaluator", registry.evaluators)]
    for group, kind_of in plugins:
        for _, name, cls, _ in kind_of.items():
            opts = options_of(cls)
            for f in (opts.__dataclass_fields__.values() if opts else ()):
                spec = spec_of(opts, f.name)
                out.append((f"{group}.{f.name}", [f"{group}={name}"], _kind(spec, f), spec))
    for _, name, cls, _ in registry.scenarios.items():
        opts = options_of(cls)
        for f in (opts.__dataclass_fields__.values() if opts else ()):
            spec = spec_of(opts, f.name)
            out.append((f"scenario.options.{f.name}", [f"scenario={name}"], _kind(spec, f), spec))
    for _, name, factory, _ in registry.sinks.items():
        opts = options_of(factory)
        group = sink_group(factory)
        for f in (opts.__dataclass_fields__.values() if opts else ()):
            spec = spec_of(opts, f.name)
            key = f"{group}.{f.name}" if group else f"sink_options.{name}.{f.name}"
            select = [] if group else [f"sinks=[journal,{name}]"] if name != "journal" else []
            out.append((key, select, _kind(spec, f), spec))
    return out


def _kind(spec, f) -> str:
    if spec is None:
        t = str(f.type)
        return "integer" if "int" in t and "float" not in t else "bool" if "bool" in t else "number"
    if spec.kind == "number":
        return "integer" if spec.integer else "number"
    return spec.kind


def _value(text: str) -> object:
    """The value an override's text becomes (for the declared-bounds test of an accepted case)."""
    if text in ("''", "null"):
        return None if text == "null" else ""
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def attempt(argv: list[str], known, run_dir: Path) -> tuple[int | None, str]:
    """The pgrc command's precheck of ``argv``: (exit code or None if accepted, stderr)."""
    from pgrc.commands.precheck import precheck

    err = io.StringIO()
    code: int | None = None
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            precheck(argv + [f"hydra.run.dir={run_dir}"], known)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException as exc:  # noqa: BLE001 (a traceback is what the study looks for)
            import traceback

            traceback.print_exc(file=err)
            code = -1
    return code, err.getvalue()


def classify(key: str, value: str, spec, code: int | None, stderr: str, run_dir: Path) -> str:
    lines = [line for line in stderr.splitlines() if line.strip() and "UserWarning" not in line]
    if run_dir.exists():
        return "unclean"
    if code is None:
        if spec is not None and spec.kind != "any" and spec.accepts(_value(value)):
            return "extreme" if value in EXTREME else "valid"
        if spec is not None and spec.kind == "text" and value not in ("''", "null"):
            return "valid"  # a text option takes any non-empty string: 1 and [1,2] are text too
        return "review"
    leaf = key.rsplit(".", 1)[-1]
    if code == 2 and len(lines) == 1 and lines[0].startswith("pgrc: error: ") and leaf in lines[0] \
            and "Traceback" not in stderr:
        return "refused"
    return "unclean"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keys", default="*", help="only the keys matching this glob (e.g. 'algorithm.*')")
    ap.add_argument("--show", choices=("problems", "accepted", "all"), default="problems",
                    help="problems: unclean and review cases; accepted: also the valid ones; all: every case")
    ap.add_argument("--smoke", action="store_true", help="a few keys only (seconds)")
    ap.add_argument("--recheck", type=Path, help="only the cases an earlier run of this study printed (its output "
                                                 "file): what became of what got through")
    args = ap.parse_args(argv)

    from pgrc.commands.run import register_configs

    known = register_configs(BASE)
    todo = [k for k in keys() if fnmatch.fnmatch(k[0], args.keys)]
    if args.smoke:
        todo = [k for k in todo if k[0] == "evaluator.timeout_s"][:1]
    kinds = {"number": NUMBER, "integer": INTEGER, "bool": BOOL, "choice": CHOICE, "text": TEXT, "any": TEXT}
    if args.recheck is not None:  # "<outcome> [select ...] KEY=VALUE  <what was said>" lines
        wanted = {}
        for line in args.recheck.read_text(encoding="utf-8").splitlines():
            outcome, _, rest = line.partition(" ")
            words = rest.strip().split("  ")[0].split()
            if words and outcome in ("unclean", "review", "extreme", "valid", "refused"):
                key, _, value = words[-1].partition("=")
                wanted.setdefault((key, tuple(words[:-1])), []).append(value)
        todo = [k for k in todo if (k[0], tuple(k[1])) in wanted]
        kinds = {}
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        seen = set()
        for key, select, kind, spec in todo:
            for value in (kinds[kind] if args.recheck is None else wanted[(key, tuple(select))]):
                case = (key, tuple(select), value)
                if case in seen:
                    continue
                seen.add(case)
                code, stderr = attempt(BASE + select + [f"{key}={value}"], known, run_dir)
                outcome = classify(key, value, spec, code, stderr, run_dir)
                counts[outcome] = counts.get(outcome, 0) + 1
                if args.show == "all" or outcome in ("unclean", "review", "extreme") or \
                        args.show == "accepted" and outcome == "valid":
                    said = stderr.strip().splitlines()[-1][:160] if stderr.strip() else ""
                    print(f"{outcome:8} {' '.join(select + [f'{key}={value}'])}  {said}")
    total = sum(counts.values())
    valid = counts.get("valid", 0) + counts.get("extreme", 0)
    print(f"{total} cases: refused {counts.get('refused', 0)}, accepted as valid {valid}, "
          f"of them extreme {counts.get('extreme', 0)}, review {counts.get('review', 0)}, unclean {counts.get('unclean', 0)}")
    return 1 if counts.get("unclean") else 0


if __name__ == "__main__":
    sys.exit(main())
