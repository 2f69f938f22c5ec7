"""``pgrc-resume RUN_DIR [overrides]``: continue an interrupted, killed or stopped run in its own
directory (docs/resume.md). What a resume reads and refuses is ``pgrc.runs.resume``; this is its command
line, which runs the continued run through ``pgrc.api.run``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Sequence

from pgrc.errors import PgrcError
from pgrc.runs import runfiles
from pgrc.runs.resume import (
    ITERATIONS,
    JOURNAL,
    SNAPSHOT,
    check_resumable,
    load_config,
    read_prefix,
    run_dirs,
    status_of,
    trusted_names,
    verify_finished,
)


def main(argv: Sequence[str] | None = None) -> None:
    from pgrc.api import run
    from pgrc.runs import interrupt

    parser = argparse.ArgumentParser(
        prog="pgrc-resume",
        description="Continue an interrupted, killed or stopped pgrc run in its own directory: the journal is "
                    "replayed (no experiment runs twice) and the run goes on; the final results.json is the one "
                    "an uninterrupted run writes. A multirun directory: every unfinished run in it.")
    parser.add_argument("run_dir", help="the run directory (or a multirun directory)")
    parser.add_argument("overrides", nargs="*", help="evaluator=NAME, evaluator.*, rerun.* or progress=... (e.g. evaluator=process evaluator.workers=4)")
    args = parser.parse_args(argv)
    root = Path(args.run_dir)
    if not root.is_dir():
        _fail(f"{root}: no such directory")
    dirs = run_dirs(root)
    if not dirs:
        _fail(f"{root} holds no pgrc run (no {SNAPSHOT} in it or in its subdirectories)")
    code = 0
    for d in dirs:
        claimed = False
        try:
            claimed = runfiles.claim_existing(d)  # first: a live run, or another resume of it, is refused here
            status = status_of(d)
            if status == "ok":
                verify_finished(d)  # its results.json and journal as the run wrote them
                print(f"pgrc-resume: {d}: finished already (results.json status ok)", file=sys.stderr)
                continue
            cfg = load_config(d, args.overrides)
            n = len(read_prefix(d / JOURNAL)[0])  # the journal's chain checked: data first
            read_prefix(d / ITERATIONS)
            for line in trusted_names(cfg):  # said before the plugins are imported, the cluster joined
                print(f"pgrc-resume: {d}: {line}", file=sys.stderr)
            registry, plan = check_resumable(d, cfg)
            print(f"pgrc-resume: {d}: {status}, {n} evaluations in the journal; replaying them, then going on",
                  file=sys.stderr)
            run(cfg, d, resume=True, registry=registry, plan=plan)
        except PgrcError as exc:
            if os.environ.get("HYDRA_FULL_ERROR") == "1":
                raise
            print(f"pgrc-resume: error: {exc}", file=sys.stderr)
            code = code or 2
            if len(dirs) == 1:
                break
        except KeyboardInterrupt:
            print(f"pgrc-resume: {d}: interrupted again; resume it with 'pgrc-resume {d}'", file=sys.stderr)
            raise SystemExit(interrupt.exit_code())
        finally:
            if claimed:
                runfiles.release(d)
    raise SystemExit(code)


def _fail(message: str) -> None:
    print(f"pgrc-resume: error: {message}", file=sys.stderr)
    raise SystemExit(2)


if __name__ == "__main__":
    main()
