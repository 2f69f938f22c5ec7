"""``pgrc-bench``: the studies of experiments/ as one suite (docs/studies.md).

    pgrc-bench --list                         # every study and its one-line description
    pgrc-bench NAME [--seeds N] [--workers N] [--smoke] [--out DIR] [-- extra args]
    pgrc-bench report NAME                    # docs/reports/NAME.md from NAME's last run

A study is a script ``experiments/NAME.py`` of the checkout (files starting with ``_`` are
shared modules, not studies) that declares itself at module level::

    from pgrc.commands.bench import Study

    STUDY = Study(doc="one line", smoke=["--seeds", "1"], expect="a word of the smoke output",
                  seeds="--seeds", workers="--workers", out="--out", out_file=None)

``pgrc-bench`` reads that declaration without importing the study (its arguments must be
literals) and runs the study as ``python experiments/NAME.py ARGS`` — the same command the docs
quote, which keeps working on its own. ARGS are, in order: the study's ``smoke`` arguments
(``--smoke``), its ``seeds`` option with N, its ``workers`` option with N, its ``out`` option with
DIR (or DIR/``out_file`` when the option takes a file), then the extra arguments after ``--``.
A ``--seeds`` or ``--workers`` the study has not declared is refused; ``--out`` without the
study's ``out`` option only places pgrc-bench's copy. The study's output streams through; a copy of it
and a record of the run (command, commit, machine, load, wall time, exit status) go to
``outputs/bench/NAME/`` (``stdout.txt``, ``run.json``), or to DIR with ``--out``.

The studies live in the source checkout, beside the installed ``pgrc`` package of an editable
install (``pip install -e .``); a wheel install has none, and ``pgrc-bench`` says so.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import ModuleType


@dataclass(frozen=True)
class Study:
    """A study's declaration (``STUDY = Study(...)`` in ``experiments/NAME.py``)."""

    doc: str  # one line: what the study measures
    smoke: list[str] = field(default_factory=list)  # arguments of a run of seconds that keeps the study from rotting
    expect: str = ""  # text the smoke run's output contains (tests/test_experiments_smoke.py checks it)
    seeds: str | None = None  # the study's option that takes pgrc-bench's --seeds N
    workers: str | None = None  # the study's option that takes --workers N
    out: str | None = None  # the study's option that takes --out DIR
    out_file: str | None = None  # when ``out`` takes a file: its name inside DIR

    def arguments(self, *, smoke: bool = False, seeds: int | None = None, workers: int | None = None,
                  out: Path | None = None, extra: list[str] = (), name: str = "the study") -> list[str]:
        """The study's own command-line arguments for pgrc-bench's options (ValueError for an
        option the study has not declared)."""
        args = list(self.smoke) if smoke else []
        for option, value, flag in (("--seeds", seeds, self.seeds), ("--workers", workers, self.workers),
                                    ("--out", out, self.out)):
            if value is None:
                continue
            if flag is None and option == "--out":
                continue  # DIR holds only pgrc-bench's copy of the output and its record
            if flag is None:
                raise ValueError(f"{name} takes no {option} (its own options: python experiments/{name}.py --help)")
            if option == "--out" and self.out_file:
                value = Path(value) / self.out_file
            args += [flag, str(value)]
        return args + list(extra)


# -- discovery ---------------------------------------------------------------------------------------


class NoStudies(RuntimeError):
    pass


def experiments_dir(package_dir: Path | None = None) -> Path:
    """experiments/ of the checkout the running pgrc was installed from (editable install)."""
    import pgrc

    package_dir = Path(package_dir or Path(pgrc.__file__).resolve().parent)
    d = package_dir.parent / "experiments"
    if not d.is_dir():
        raise NoStudies(f"pgrc-bench: no studies: {d} does not exist (the studies live in pgrc's source checkout; "
                        "install it with pip install -e <checkout>)")
    return d


def declaration(path: Path) -> Study | None:
    """The ``STUDY = Study(...)`` of a study file, read without running it (None if it has none)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name)
                and node.targets[0].id == "STUDY" and isinstance(node.value, ast.Call)
                and isinstance(node.value.func, ast.Name) and node.value.func.id == "Study"):
            if node.value.args:
                raise ValueError(f"{path}: Study(...) takes keyword arguments only")
            known = {f.name for f in fields(Study)}
            kw = {}
            for k in node.value.keywords:
                if k.arg not in known:
                    raise ValueError(f"{path}: Study has no field {k.arg!r} (fields: {', '.join(sorted(known))})")
                try:
                    kw[k.arg] = ast.literal_eval(k.value)
                except ValueError:
                    raise ValueError(f"{path}: Study's {k.arg} must be a literal") from None
            return Study(**kw)
    return None


def studies(directory: Path | None = None) -> dict[str, tuple[Path, Study | None]]:
    """{name: (path, declaration)} of every study of ``directory`` (default ``experiments_dir()``)."""
    directory = directory or experiments_dir()
    return {p.stem: (p, declaration(p)) for p in sorted(directory.glob("*.py")) if not p.name.startswith("_")}


def shared(study_file: str, *names: str) -> None:
    """Make the shared modules of experiments/ (default ``_common``) importable by name for the
    study ``study_file``, also when the study is loaded from its path rather than run as a script
    (a test's ``spec_from_file_location``): each is loaded once, from the study's own directory,
    into ``sys.modules``. A study then imports them as usual (``from _common import walk``)."""
    directory = Path(study_file).resolve().parent
    for name in names or ("_common",):
        if name in sys.modules:
            continue
        spec = importlib.util.spec_from_file_location(name, directory / f"{name}.py")
        module: ModuleType = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise


# -- provenance --------------------------------------------------------------------------------------


def commit(checkout: Path) -> str:
    """HEAD of the checkout, ``+dirty`` when tracked files differ from it ('unknown' without git)."""
    try:
        head = subprocess.run(["git", "-C", str(checkout), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(checkout), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return (head + ("+dirty" if dirty else "")) if head else "unknown"


def machine() -> dict:
    return {"host": platform.node(), "cpus": os.cpu_count(), "system": platform.platform(terse=True),
            "python": platform.python_version()}


# -- running -----------------------------------------------------------------------------------------


def run_study(name: str, path: Path, args: list[str], out_dir: Path) -> int:
    """Run ``python path args`` with its output streamed and copied into ``out_dir/stdout.txt``;
    ``out_dir/run.json`` records the run. Returns the study's exit status."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, str(path), *args]
    record = {"study": name, "command": " ".join(["python", f"experiments/{path.name}", *args]),
              "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "commit": commit(path.parent.parent),
              "machine": machine(), "load_before": os.getloadavg()[0]}
    start = time.perf_counter()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(out_dir / "stdout.txt", "w", encoding="utf-8") as copy:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, env=env, text=True, encoding="utf-8", errors="replace")
        try:
            for line in proc.stdout:
                sys.stdout.write(line)
                sys.stdout.flush()
                copy.write(line)
            status = proc.wait()
        except KeyboardInterrupt:
            proc.wait()
            status = 130
    record.update(wall_s=time.perf_counter() - start, load_after=os.getloadavg()[0], status=status)
    (out_dir / "run.json").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return status


def list_studies(found: dict[str, tuple[Path, Study | None]]) -> str:
    width = max(map(len, found), default=0)
    return "\n".join(f"{name:{width}s}  {s.doc if s else '(no STUDY declaration)'}" for name, (_, s) in found.items())


# -- the report --------------------------------------------------------------------------------------


def report(name: str, out_dir: Path, checkout: Path) -> Path:
    """docs/reports/NAME.md from the study's last run in ``out_dir`` (its run.json and stdout.txt)."""
    rec = json.loads((out_dir / "run.json").read_text(encoding="utf-8"))
    text = (out_dir / "stdout.txt").read_text(encoding="utf-8")
    m = rec["machine"]
    lines = [f"# {name}", "", f"Made by `pgrc-bench {name}`: `{rec['command']}` on {rec['date']}, "
             f"commit {rec['commit']}, {m['host']} ({m['cpus']} cores, {m['system']}, Python {m['python']}), "
             f"load average {rec['load_before']:.2f} before and {rec['load_after']:.2f} after, "
             f"{rec['wall_s']:.0f} s of wall time, exit status {rec['status']}. Timings on a shared machine are "
             "upper bounds.", "", "```text", text.rstrip("\n"), "```", ""]
    path = checkout / "docs" / "reports" / f"{name}.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


# -- the command line --------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    from pgrc.commands import OneLineParser

    ap = OneLineParser(prog="pgrc-bench", description="Run one study of experiments/ (docs/studies.md).")
    ap.add_argument("name", nargs="?", help="the study (pgrc-bench --list), or 'report'")
    ap.add_argument("target", nargs="?", help="with 'report': the study whose last run becomes docs/reports/NAME.md")
    ap.add_argument("--list", action="store_true", help="every study with its one-line description")
    ap.add_argument("--seeds", type=int, default=None, help="the study's seeds (its own option, e.g. --seeds or --fresh)")
    ap.add_argument("--workers", type=int, default=None, help="the study's worker processes")
    ap.add_argument("--smoke", action="store_true", help="the study's tiny arguments: seconds, no figures worth quoting")
    ap.add_argument("--out", type=Path, default=None,
                    help="the study's output directory, and where pgrc-bench keeps its copy of the output and the "
                         "run's record (default: the study's own default under outputs/; the copy in outputs/bench/NAME)")
    args = ap.parse_args(argv)
    try:
        found = studies()
    except NoStudies as e:
        print(e, file=sys.stderr)
        return 2
    if args.list:
        print(list_studies(found))
        return 0
    if args.name is None:
        ap.error("name a study (pgrc-bench --list shows them)")
    if args.name == "report":
        if args.target not in found:
            ap.error(f"report: name a study: {', '.join(found)}")
        out_dir = args.out or Path("outputs") / "bench" / args.target
        if not (out_dir / "run.json").is_file():
            print(f"pgrc-bench report: no run of {args.target} in {out_dir} (run pgrc-bench {args.target} first)",
                  file=sys.stderr)
            return 2
        path = report(args.target, out_dir, experiments_dir().parent)
        print(f"wrote {path}")
        return 0
    if args.target is not None:
        ap.error(f"unexpected argument {args.target!r} (the study's own arguments go after --)")
    if args.name not in found:
        ap.error(f"no study {args.name!r} in {experiments_dir()} (pgrc-bench --list shows them)")
    path, study = found[args.name]
    if study is None:
        ap.error(f"{path} declares no STUDY")
    try:
        study_args = study.arguments(smoke=args.smoke, seeds=args.seeds, workers=args.workers, out=args.out,
                                     extra=extra, name=args.name)
    except ValueError as e:
        ap.error(str(e))
    out_dir = args.out or Path("outputs") / "bench" / args.name
    status = run_study(args.name, path, study_args, out_dir)
    own = (f"; the study's own output in {args.out}" if args.out and study.out else
           "; the study's own output where its lines above say" if not args.out else "")
    print(f"pgrc-bench: {args.name} exited {status}; its output and the run's record: {out_dir.resolve()} "
          f"(stdout.txt, run.json){own}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
