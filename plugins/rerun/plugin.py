"""Registers the ``rerun`` sink. Rerun and MuJoCo are imported only when the sink is built."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from pgrc.options import check_fields, option
from pgrc.hookspecs import hookimpl


@dataclass
class RerunOptions:
    """The ``rerun.*`` keys (``rerun=off|save|spawn|connect`` are presets of ``mode``)."""

    mode: str = option("off", "off | save (run_dir/pgrc.rrd) | spawn (start a viewer) | connect (a running viewer)",
                       choices=("off", "save", "spawn", "connect"))
    rollouts: str = option("centers", "which rollouts to log: none | centers (each iteration's center, the "
                           "finals) | all", choices=("none", "centers", "all"))
    url: Optional[str] = option(None, "connect: the viewer's gRPC url", free=True, none="rerun's default")
    port: int = option(9876, "spawn: the viewer's TCP port", low=1, high=65535, integer=True)
    flush_interval: float = option(1.0, "seconds between sends of the buffered learning scalars", low=0, high=3600,
                                   low_open=True)

    def __post_init__(self) -> None:
        check_fields(self, "rerun")  # each field against its bounds (option metadata)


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
make_rerun_sink.config_group = "rerun"  # its options are the top-level rerun group (rerun=save, rerun.KEY)
make_rerun_sink.from_run = rerun_part


@hookimpl
def pgrc_register_sinks(register):
    register("rerun", make_rerun_sink)
