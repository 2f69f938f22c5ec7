"""The Rerun sink: the world, the recorded rollouts and the learning metrics in one recording.

Entity paths and timelines are listed in ``entities`` (and docs/rerun.md). The recording is
deterministic: its id is derived from the run (scenario, algorithm, seed), no wall-clock
``log_time`` timeline and no start-time property are written, so equal runs give recordings with
equal content (Rerun's chunk and row ids are time-based, so the bytes still differ).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pgrc.errors import PgrcError
from pgrc.runs.sinks import RunInfo, Sink
from pgrc.world import Trace

from .blueprint import default_blueprint
from .learning import LearningLogger
from .mjcf_logger import WorldModel, log_static_world
from .rollouts import clear_rollouts, log_rollout

MODES = ("save", "spawn", "connect")
ROLLOUTS = ("centers", "all", "none")
#: Roles whose rollouts ``rollouts="centers"`` records.
CENTER_ROLES = frozenset({"center", "final"})
APPLICATION_ID = "pgrc"
FILE_NAME = "pgrc.rrd"


def recording_id(info: RunInfo) -> str:
    """The recording id of a run: the same run, the same id (a viewer merges equal ids)."""
    scenario = getattr(info.scenario, "name", type(info.scenario).__name__)
    return f"pgrc-{scenario}-{info.algorithm}-seed{info.seed}"


def open_recording(
    rec_id: str,
    mode: str = "save",
    path: Path | None = None,
    url: str | None = None,
    port: int = 9876,
    blueprint: Any = None,
    name: str | None = None,
) -> Any:
    """A ``RecordingStream`` writing to ``path`` (save), a new viewer (spawn) or ``url`` (connect)."""
    import rerun as rr

    if mode not in MODES:
        raise PgrcError(f"rerun.mode: unknown mode {mode!r}; known: {', '.join(MODES)}")
    if mode == "connect":
        check_viewer(url)
    elif mode == "spawn":
        check_display()
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=rec_id, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    if mode == "save":
        from pgrc.runs.runfiles import refuse_link

        refuse_link(path)  # Rerun opens the file itself: a link there would be written through
        rec.save(path, default_blueprint=blueprint)
    elif mode == "spawn":
        rec.spawn(port=port, default_blueprint=blueprint)
    else:
        rec.connect_grpc(url, default_blueprint=blueprint)
    if mode == "spawn":
        check_viewer(f"rerun+http://127.0.0.1:{port}/proxy", timeout=CONNECT_TIMEOUT, what="the spawned viewer")
    if name:
        rec.send_recording_name(name)
    return rec


#: seconds to wait for a viewer's port (connect, spawn) and for the last flush
CONNECT_TIMEOUT = 3.0
FLUSH_TIMEOUT = 10.0
DEFAULT_URL = "rerun+http://127.0.0.1:9876/proxy"


def check_viewer(url: str | None, timeout: float = CONNECT_TIMEOUT, what: str = "a Rerun viewer") -> None:
    """Raise PgrcError unless something listens at the viewer's host and port within ``timeout`` s
    (``connect_grpc`` itself returns at once and then blocks logging calls while it retries)."""
    import socket
    import time
    from urllib.parse import urlparse

    u = urlparse((url or DEFAULT_URL).replace("rerun+http", "http").replace("rerun+https", "https").replace("rerun://", "http://"))
    host, port = u.hostname or "127.0.0.1", u.port or 9876
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection((host, port), timeout=min(1.0, timeout)).close()
            return
        except OSError as exc:
            if time.monotonic() >= deadline:
                raise PgrcError(f"rerun: no viewer answers at {url or DEFAULT_URL} ({what}, {exc.strerror or exc} "
                                f"after {timeout:.0f} s); start one with 'rerun', or use rerun=save and open "
                                f"pgrc.rrd later") from None
            time.sleep(0.2)


def check_display() -> None:
    """``spawn`` opens a window: without a display the viewer exits and the run would wait for it."""
    import os
    import sys

    if sys.platform.startswith("linux") and not any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")):
        raise PgrcError("rerun=spawn: no display (DISPLAY and WAYLAND_DISPLAY are unset), the viewer cannot open; "
                        "use rerun=save and open pgrc.rrd later, or rerun=connect to a viewer elsewhere")


def close_recording(rec: Any, timeout: float = FLUSH_TIMEOUT) -> None:
    """Flush everything (at most ``timeout`` s) and close the file or connection (writes the .rrd
    footer). A flush that times out raises PgrcError after the stream is closed."""
    error = None
    try:
        rec.flush(timeout_sec=timeout)
    except Exception as exc:  # a viewer that went away: the data cannot be delivered
        error = exc
    rec.disconnect()
    if error is not None:
        raise PgrcError(f"rerun: could not deliver the recording within {timeout:.0f} s ({error})")


class RerunSink(Sink):
    """Streams a run to Rerun.

    :param run_dir: the run directory; ``mode="save"`` writes ``run_dir/pgrc.rrd``.
    :param mode: ``save`` (a file), ``spawn`` (start a viewer and stream to it) or ``connect``
        (stream to a running viewer at ``url``).
    :param rollouts: which evaluations' experiments are recorded and drawn: ``centers`` (the
        centers and the final re-evaluations), ``all``, or ``none``.
    :param url: the viewer's gRPC url for ``connect`` (default ``rerun+http://127.0.0.1:9876/proxy``).
    :param port: the port of the viewer ``spawn`` starts.
    :param recording_id: overrides the id derived from the run (scenario, algorithm, seed).
    :param file: the file name for ``save``, relative to ``run_dir``.
    :param flush_interval: seconds between sends of the buffered learning scalars (a live
        viewer lags by at most this much).
    """

    def __init__(
        self,
        run_dir: str | Path,
        mode: str = "save",
        rollouts: str = "centers",
        url: str | None = None,
        port: int = 9876,
        recording_id: str | None = None,
        file: str = FILE_NAME,
        flush_interval: float = 1.0,
    ) -> None:
        if mode not in MODES:
            raise PgrcError(f"rerun.mode: unknown mode {mode!r}; known: {', '.join(MODES)}")
        if rollouts not in ROLLOUTS:
            raise PgrcError(f"rerun.rollouts: unknown value {rollouts!r}; known: {', '.join(ROLLOUTS)}")
        self.run_dir = Path(run_dir)
        self.mode, self.rollouts, self.url, self.port = mode, rollouts, url, port
        self.recording_id, self.file, self.flush_interval = recording_id, file, flush_interval
        self.rec: Any = None
        self.world: WorldModel | None = None
        self.learning: LearningLogger | None = None
        self._last_rollout: int | None = None
        self._max_index = -1
        self._finals: dict[str, list[int]] = {}  # strategies -> [index, next repeat]

    @property
    def path(self) -> Path:
        return self.run_dir / self.file

    def record_rollouts(self, role: str) -> bool:
        if self.rollouts == "all":
            return True
        return self.rollouts == "centers" and role in CENTER_ROLES

    def open(self, info: RunInfo) -> None:
        if self.mode == "save":
            self.run_dir.mkdir(parents=True, exist_ok=True)
        self.rec = open_recording(
            self.recording_id or recording_id(info), self.mode, path=self.path, url=self.url,
            port=self.port, blueprint=default_blueprint(),
            name=f"pgrc {info.algorithm} seed {info.seed}",
        )
        self.learning = LearningLogger(self.rec, info.relevance_threshold, self.flush_interval)
        xml = info.scenario.scene_xml()
        if xml:
            self.world = WorldModel.from_xml(xml)
            log_static_world(self.rec, self.world)

    def evaluation(self, record: dict[str, Any], traces: list[Trace]) -> None:
        index, first_repeat = self._place(record, len(traces))
        self.learning.evaluation(record, index)
        recorded = [(first_repeat + r, t) for r, t in enumerate(traces) if t.frames is not None]
        if not recorded:
            return
        if self._last_rollout is not None and self._last_rollout < index:
            clear_rollouts(self.rec, self._last_rollout, at=index)
        for repeat, trace in recorded:
            log_rollout(self.rec, self.world, trace.frames, index, repeat, trace.phases)
        self._last_rollout = index

    def _place(self, record: dict[str, Any], n_traces: int) -> tuple[int, int]:
        """(evaluation index, first repeat number) of a record.

        The final re-evaluations come without an index, one experiment per record: each strategy
        gets the next index after everything seen so far, and its experiments count up."""
        if record.get("index") is not None:
            index = int(record["index"])
            self._max_index = max(self._max_index, index)
            return index, 0
        key = ",".join(str(s) for s in record.get("strategies") or [record.get("session", "")])
        if key not in self._finals:
            self._max_index += 1
            self._finals[key] = [self._max_index, 0]
        place = self._finals[key]
        first_repeat = place[1]
        place[1] += n_traces
        return place[0], first_repeat

    def iteration(self, record: dict[str, Any]) -> None:
        self.learning.iteration(record)

    def message(self, text: str) -> None:
        if self.learning is not None:
            self.learning.message(text)

    def close(self, results: dict[str, Any]) -> None:
        if self.rec is None:
            return
        best = results.get("best") or {}
        if best:
            self.learning.message(f"best: {best.get('strategy')} fitness {best.get('fitness')}")
        self.learning.flush()
        close_recording(self.rec)
        self.rec = None
