"""Registers the ``rerun`` sink. Rerun and MuJoCo are imported only when the sink is built."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from pgrc.errors import ConfigError
from pgrc.hookspecs import hookimpl


@dataclass
class RerunOptions:
    """The ``rerun.*`` keys (``rerun=off|save|spawn|connect`` are presets of ``mode``)."""

    mode: str = "off"  # off | save (run_dir/pgrc.rrd) | spawn (start a viewer) | connect (a running viewer)
    rollouts: str = "centers"  # which rollouts to log: none | centers (each iteration's center, the finals) | all
    url: Optional[str] = None  # connect: the viewer's gRPC url (null: rerun's default)
    port: int = 9876  # spawn: the viewer's port
    flush_interval: float = 1.0  # s between sends of the buffered learning scalars

    def __post_init__(self) -> None:
        if self.mode not in ("off", "save", "spawn", "connect"):
            raise ConfigError(f"rerun.mode={self.mode!r} is invalid; valid: off, save, spawn, connect")
        if self.rollouts not in ("none", "centers", "all"):
            raise ConfigError(f"rerun.rollouts={self.rollouts!r} is invalid; valid: none, centers, all")
        if not (isinstance(self.port, int) and 0 < self.port < 65536):
            raise ConfigError(f"rerun.port={self.port!r} is invalid; a TCP port in 1..65535")
        if not (isinstance(self.flush_interval, (int, float)) and math.isfinite(self.flush_interval)
                and 0 < self.flush_interval <= 3600):
            raise ConfigError(f"rerun.flush_interval={self.flush_interval!r} is invalid; seconds in (0, 3600]")


def make_rerun_sink(run_dir: str | Path, **options: Any):
    """A Rerun recording of the run: learning curves, the scene, rollouts (rerun=save|spawn|connect).

    ``(run_dir, **options) -> RerunSink``; options: the fields of ``RerunOptions``."""
    from .rerun_sink import RerunSink

    if options.get("mode", "off") == "off":
        return None  # rerun=off: no sink
    return RerunSink(run_dir, **options)


def rerun_part(state: Any) -> dict[str, Any]:
    """A resumed run's recording goes on in a further file: pgrc.rrd, then pgrc.part2.rrd, ..."""
    if not state.resume or not (Path(state.run_dir) / "pgrc.rrd").exists():
        return {}
    n = 2
    while (Path(state.run_dir) / f"pgrc.part{n}.rrd").exists():
        n += 1
    return {"file": f"pgrc.part{n}.rrd"}


make_rerun_sink.Options = RerunOptions
make_rerun_sink.from_run = rerun_part


@hookimpl
def pgrc_register_sinks(register):
    register("rerun", make_rerun_sink)
