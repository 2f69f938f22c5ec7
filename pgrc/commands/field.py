"""``pgrc-field RUN_DIR``: the field page of a manual run, a web page for the person who scores its
experiments (docs/robot-in-the-loop.md). It answers through the files and the lock ``pgrc-tell`` uses,
so the terminal, the bridges and the page can be mixed in one run.

It listens on 127.0.0.1 by default. With another ``--host`` (the field's network: a tablet) every
request needs a secret token, printed at start in the page's address (``?token=...``); a request
without it is refused (403).
"""

from __future__ import annotations

import argparse
import secrets
import socket
import sys
from pathlib import Path
from typing import Sequence

from pgrc.errors import PgrcError
from pgrc.field import LOOPBACK

PROG = "pgrc-field"


def _fail(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (not argparse's usage block)
        _fail(f"{message} (usage: {PROG} RUN_DIR [--host HOST] [--port PORT])")


def _free_port(host: str, port: int) -> int:
    """``port`` if it can be bound on ``host`` (0: a free one), else a one-line refusal."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            _fail(f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc}); give another --port")
        return int(s.getsockname()[1])


def main(argv: Sequence[str] | None = None) -> None:
    ap = _Parser(prog=PROG, description="Serve the field page of a manual run (evaluator=manual): the pending "
                 "experiments with their parameters and one form each, progress, the learning curve and the race; "
                 "answers are journaled in answers.jsonl as pgrc-tell journals them.")
    ap.add_argument("run_dir")
    ap.add_argument("--host", default="127.0.0.1",
                    help="address to listen on (default 127.0.0.1; any other needs the printed token)")
    ap.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free one)")
    args = ap.parse_args(argv)
    if not 0 <= args.port <= 65535:
        _fail(f"--port {args.port}: valid: 0..65535")
    d = Path(args.run_dir)
    if not (d / "run.json").is_file():
        _fail(f"{d} holds no pgrc run (no run.json)")
    try:
        import starlette  # noqa: F401
        import uvicorn
    except ImportError:
        _fail('the field page needs its web stack (Starlette, uvicorn): pip install -e ".[field]"')
    from pgrc.field.app import create_app
    from pgrc.field.state import FieldState
    from pgrc.runs.resume import load_config, trusted_names

    try:
        cfg = load_config(d)
        evaluator = cfg.evaluator.get("name") if isinstance(cfg.evaluator, dict) else None
        if evaluator != "manual":
            _fail(f"{d} is not a manual run (evaluator={evaluator}); the field page scores runs with evaluator=manual")
        for line in trusted_names(cfg):  # said before the run's plugin modules are imported
            print(f"{PROG}: {d}: {line}", file=sys.stderr)
        state = FieldState(d)
    except PgrcError as exc:
        _fail(str(exc))
    port = _free_port(args.host, args.port)
    token = None if args.host in LOOPBACK else secrets.token_urlsafe(24)
    shown = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{shown}:{port}/" + (f"?token={token}" if token else "")
    print(f"{PROG}: the field page of {d}: {url}", flush=True)
    if token:
        print(f"{PROG}: serving beyond 127.0.0.1: open the address with its token (requests without it are refused)",
              flush=True)
    print(f"{PROG}: Ctrl-C stops it; every answer it said was saved is in {d / 'answers.jsonl'}", flush=True)
    uvicorn.run(create_app(d, token, state), host=args.host, port=port, log_level="warning", access_log=False,
                timeout_graceful_shutdown=1)
