"""Where a run comes from: versions, the git commit of a checkout, the host, the command line.

Written into ``run.json`` when a run starts and copied into ``results.json`` (key ``provenance``);
each ``pgrc-resume`` of the run adds an entry to ``provenance.resumes``.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("pgrc", "mujoco", "numpy", "rerun-sdk", "hydra-core", "omegaconf", "pluggy", "matplotlib")


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def git_commit(path: Path | None = None) -> dict[str, Any] | None:
    """The commit (and whether the tree has uncommitted changes) of the checkout pgrc runs from;
    None when pgrc is installed from a wheel, or git is missing."""
    import pgrc

    root = path or Path(pgrc.__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": head, "dirty": bool(dirty), "path": str(root)}


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def command_line(argv: list[str] | None = None) -> str:
    argv = list(sys.argv if argv is None else argv)
    if argv:
        argv[0] = Path(argv[0]).name
    return shlex.join(argv)


def collect(argv: list[str] | None = None) -> dict[str, Any]:
    """The provenance record of this process."""
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {
        "versions": {"python": platform.python_version(), **{d: _version(d) for d in PACKAGES}},
        "git": git_commit(),
        "host": {"name": platform.node(), "platform": platform.platform(), "cpus": os.cpu_count(),
                 "usable_cpus": usable},
        "command": command_line(argv),
        "cwd": os.getcwd(),
        "started": now(),
    }
