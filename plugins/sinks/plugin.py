"""Registers the ``rerun`` sink. Rerun and MuJoCo are imported only when the sink is built."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pgrc.hookspecs import hookimpl


def make_rerun_sink(run_dir: str | Path, **options: Any):
    """``(run_dir, **options) -> RerunSink``; options: mode, rollouts, url, port, recording_id, file."""
    from .rerun_sink import RerunSink

    return RerunSink(run_dir, **options)


@hookimpl
def pgrc_register_sinks(register):
    register("rerun", make_rerun_sink)
