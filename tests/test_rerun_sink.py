"""The Rerun sink writes the world, rollouts and learning metrics where docs/rerun.md says.

A small real MJCF world (a floor, a goal, a ball and a two-body "robot" with a mesh) is stepped by
a real ``pgrc.world.Scenario``; the sink saves a real ``.rrd`` that is read back with
``rerun.chunk.RrdReader``.
"""

from __future__ import annotations

import math
from datetime import timedelta
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pytest

from pgrc.runs.sinks import RunInfo
from pgrc.world import Behavior, Frames, Phase, Scenario, Trace

import mujoco  # noqa: E402  (real dependencies: no skipping)
from rerun.chunk import RrdReader  # noqa: E402

from pgrc_plugins.rerun.rerun_sink import RerunSink  # noqa: E402

SCENE = """
<mujoco model="tiny-field">
  <option timestep="0.004"/>
  <asset>
    <mesh name="nose" vertex="0 0 0  0.04 0 0  0 0.04 0  0 0 0.04"/>
    <material name="grass" rgba="0.1 0.6 0.1 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="2.7 1.8 0.1" material="grass"/>
    <geom name="halfway" type="box" size="0.01 1.8 0.001" pos="0 0 0.001" rgba="1 1 1 1"/>
    <body name="goal" pos="0.5 1.5 0">
      <geom type="box" size="0.01 0.01 0.15" pos="-0.4 0 0.15"/>
      <geom type="box" size="0.01 0.01 0.15" pos="0.4 0 0.15"/>
      <geom type="cylinder" size="0.01 0.4" pos="0 0 0.3" euler="0 90 0"/>
    </body>
    <body name="torso" pos="0 0 0.2">
      <freejoint/>
      <geom type="box" size="0.1 0.06 0.03" mass="1"/>
      <geom type="mesh" mesh="nose" pos="0.1 0 0"/>
      <body name="leg" pos="0.1 0 -0.03">
        <joint name="hip" type="hinge" axis="0 1 0" damping="0.05"/>
        <geom type="capsule" size="0.01 0.04" pos="0 0 -0.04" mass="0.05"/>
      </body>
    </body>
    <body name="ball" pos="0.5 0 0.042">
      <freejoint/>
      <geom type="sphere" size="0.042" mass="0.04" rgba="1 0.5 0 1"/>
    </body>
  </worldbody>
  <actuator>
    <position joint="hip" kp="2"/>
  </actuator>
</mujoco>
"""


class Swing(Behavior):
    name = "swing"
    role = "approach"
    world = "tiny"
    timeout = 0.4

    def act(self, world: Any, rng: np.random.Generator) -> None:
        world.ctrl[0] = self.params["leg"]["amplitude"] * math.sin(8 * world.time)


class TinyScenario(Scenario):
    """Drops the robot beside the ball and swings its leg; records every body at 125 Hz."""

    name = "tiny"
    world = "tiny"

    def scene_xml(self) -> str:
        return SCENE

    def run(self, chain: Sequence[Behavior], params, rng, record: bool = False) -> Trace:
        model = mujoco.MjModel.from_xml_string(SCENE)
        data = mujoco.MjData(model)
        data.qvel[6] = 1.0 + 0.1 * rng.standard_normal()  # push the ball along x
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(model.nbody)]
        ball = names.index("ball")
        time, xpos, xquat = [], [], []
        phases = []
        for behavior in chain:
            behavior.start(data, params, rng)
            phase = Phase(behavior.name, behavior.role, start_time=data.time)
            while data.time < phase.start_time + behavior.timeout - 1e-9:
                behavior.act(data, rng)
                mujoco.mj_step(model, data, nstep=2)  # 8 ms control ticks
                if record:
                    time.append(data.time)
                    xpos.append(data.xpos.copy())
                    xquat.append(data.xquat.copy())
            phase.end_time, phase.outcome = data.time, "timeout"
            phases.append(phase)
        frames = None
        if record:
            xpos_a = np.array(xpos)
            frames = Frames(np.array(time), names, xpos_a, np.array(xquat), {"ball": xpos_a[:, ball]})
        return Trace(phases, sim_time=data.time, frames=frames)


PARAMS = {"leg": {"amplitude": 0.5}}


def _run_info(run_dir: Path) -> RunInfo:
    return RunInfo(
        run_dir=run_dir, algorithm="pgrc", seed=7, scenario=TinyScenario(),
        strategies={"S1": ["swing"], "S2": ["swing"]},
        layers=[{"index": 1, "groups": ["leg"], "parameters": ["leg.amplitude"], "terms": [],
                 "sessions": [["S1", "S2"]]}],
        parameters={"leg.amplitude": {"low": 0.0, "high": 1.0, "init": 0.5}},
        relevance_threshold=0.03,
    )


def _record(index: int, role: str, fitness: float, iteration: int = 0) -> dict[str, Any]:
    return {
        "index": index, "layer": 1, "session": "L1.0", "strategies": ["S1", "S2"],
        "iteration": iteration, "role": role, "params": {"leg.amplitude": 0.5},
        "fitness": fitness, "terms": {"approach": fitness}, "experiments": [],
        "status": "ok", "error": "",
    }


def _drive(run_dir: Path, **options: Any) -> tuple[RerunSink, list[Trace]]:
    """A short fake session: 2 policies and a center, one iteration record, then close."""
    sink = RerunSink(run_dir, **options)
    info = _run_info(run_dir)
    sink.open(info)
    scenario = info.scenario
    center_traces = []
    for index, (role, fitness) in enumerate([("policy", 0.25), ("policy", 0.5), ("center", 0.625)]):
        record = sink.record_rollouts(role)
        traces = [scenario.run([Swing()], PARAMS, np.random.default_rng([7, index, r]), record=record)
                  for r in range(2)]
        if role == "center":
            center_traces = traces
        sink.evaluation(_record(index, role, fitness), traces)
    sink.iteration({
        "layer": 1, "session": "L1.0", "iteration": 0, "center": {"leg.amplitude": 0.6},
        "center_fitness": 0.625, "gradient": {"leg.amplitude": 1.0},
        "relevance": {"leg.amplitude": 0.75}, "active": ["leg.amplitude"], "frozen": [],
        "cluster": ["L1.0"], "evaluations_used": 3,
    })
    sink.close({"best": {"strategy": "S1", "fitness": 0.625, "params": {"leg.amplitude": 0.6}}})
    return sink, center_traces


@pytest.fixture
def recording(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    sink, center_traces = _drive(tmp_path / "run")
    chunks = list(RrdReader(sink.path).stream())
    return sink, center_traces, chunks


def _rows(chunks, entity: str, static: bool = False) -> list[dict[str, Any]]:
    """Every temporal (or static) row logged to ``entity``, as {column: value}, in log order."""
    rows = []
    for chunk in chunks:
        if chunk.entity_path != "/" + entity or chunk.is_static != static:
            continue
        columns = chunk.to_record_batch().to_pydict()
        rows += [{k: v[i] for k, v in columns.items()} for i in range(chunk.num_rows)]
    return rows


def test_save_writes_rrd_in_run_dir_with_the_derived_recording_id(recording):
    sink, _, _ = recording
    assert sink.path.name == "pgrc.rrd" and sink.path.is_file()
    (entry,) = RrdReader(sink.path).recordings()
    assert entry.application_id == "pgrc"
    assert entry.recording_id == "pgrc-tiny-pgrc-seed7"
    assert RrdReader(sink.path).blueprints(), "the default blueprint travels with the recording"


def test_static_field_is_logged_once_under_world_field(recording):
    _, _, chunks = recording
    static = {c.entity_path for c in chunks if c.is_static}
    assert "/world/field/boxes" in static  # the floor plane and the halfway line
    assert {"/world/field/goal", "/world/field/goal/boxes", "/world/field/goal/cylinders"} <= static
    floor = _rows(chunks, "world/field/boxes", static=True)
    assert len(floor) == 1 and len(floor[0]["Boxes3D:half_sizes"]) == 2
    np.testing.assert_allclose(floor[0]["Boxes3D:half_sizes"][0], [2.7, 1.8, 0.0], rtol=1e-6)


def test_only_center_rollouts_are_recorded_by_default(recording):
    _, _, chunks = recording
    rollouts = {c.entity_path.split("/")[3] for c in chunks if c.entity_path.startswith("/world/rollouts/")}
    assert rollouts == {"2"}  # evaluation 2 is the center; 0 and 1 are policies
    entities = {c.entity_path for c in chunks}
    for repeat in (0, 1):
        base = f"/world/rollouts/2/{repeat}"
        assert {f"{base}/robot/torso", f"{base}/robot/torso/boxes", f"{base}/robot/torso/mesh6",
                f"{base}/robot/leg", f"{base}/robot/leg/capsules", f"{base}/ball",
                f"{base}/ball/spheres", f"{base}/ball_trail"} <= entities


def test_every_rollout_carries_the_bodies_geometry_from_the_mjcf(recording):
    """The geoms are serialized once and logged again under each rollout: the same values."""
    _, _, chunks = recording
    for repeat in (0, 1):
        (torso,) = _rows(chunks, f"world/rollouts/2/{repeat}/robot/torso/boxes")
        np.testing.assert_allclose(torso["Boxes3D:half_sizes"], [[0.1, 0.06, 0.03]], rtol=1e-6)
        assert torso["evaluation"] == 2 and "sim_time" in torso
        (leg,) = _rows(chunks, f"world/rollouts/2/{repeat}/robot/leg/capsules")
        assert leg["Capsules3D:radii"] == pytest.approx([0.01]) and leg["Capsules3D:lengths"] == pytest.approx([0.08])
        (mesh,) = _rows(chunks, f"world/rollouts/2/{repeat}/robot/torso/mesh6")
        assert len(mesh["Mesh3D:vertex_positions"]) == 4 and len(mesh["Mesh3D:triangle_indices"]) == 4


def test_body_pose_at_a_known_sim_time_matches_the_frames(recording):
    _, center_traces, chunks = recording
    frames = center_traces[1].frames
    rows = [r for r in _rows(chunks, "world/rollouts/2/1/robot/leg") if "Transform3D:translation" in r]
    on_sim_time = [r for r in rows if "sim_time" in r]
    assert len(on_sim_time) == len(frames.time)
    k, b = 20, frames.body_names.index("leg")
    row = on_sim_time[k]
    assert row["sim_time"] == timedelta(seconds=round(float(frames.time[k]), 9))
    np.testing.assert_allclose(row["Transform3D:translation"][0], frames.xpos[k, b], atol=1e-6)
    w, x, y, z = frames.xquat[k, b]
    np.testing.assert_allclose(row["Transform3D:quaternion"][0], [x, y, z, w], atol=1e-6)
    (final,) = [r for r in rows if "sim_time" not in r]  # scrubbing `evaluation` shows the end
    assert final["evaluation"] == 2
    np.testing.assert_allclose(final["Transform3D:translation"][0], frames.xpos[-1, b], atol=1e-6)
    trail = _rows(chunks, "world/rollouts/2/1/ball_trail")
    np.testing.assert_allclose(trail[0]["LineStrips3D:strips"][0], frames.extra["ball"], atol=1e-6)


def test_fitness_of_every_evaluation_is_logged_on_the_evaluation_timeline(recording):
    _, _, chunks = recording
    for strategy in ("S1", "S2"):
        policies = _rows(chunks, f"learning/fitness/{strategy}/layer1/policy")
        assert [(r["evaluation"], r["Scalars:scalars"][0]) for r in policies] == [(0, 0.25), (1, 0.5)]
        (center,) = _rows(chunks, f"learning/center/{strategy}/layer1")
        assert (center["evaluation"], center["Scalars:scalars"][0]) == (2, 0.625)
    relevance = _rows(chunks, "learning/relevance/L1.0/leg.amplitude")
    assert [(r["evaluation"], r["Scalars:scalars"][0]) for r in relevance] == [(2, 0.75)]
    (threshold,) = _rows(chunks, "learning/relevance/L1.0/threshold")
    assert threshold["Scalars:scalars"][0] == pytest.approx(0.03)
    (active,) = _rows(chunks, "learning/active/L1.0")
    assert active["Scalars:scalars"][0] == 1


def test_no_wall_clock_timeline_only_evaluation_and_sim_time(recording):
    _, _, chunks = recording
    timelines = set().union(*(c.timeline_names for c in chunks))
    assert timelines == {"evaluation", "sim_time"}


def test_equal_runs_give_equal_content(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))

    def content(run_dir: Path) -> list[tuple[str, str]]:
        """Every row but its (time-based) row id; independent of how rows were chunked."""
        sink, _ = _drive(run_dir)
        rows = []
        for chunk in RrdReader(sink.path).stream():
            columns = chunk.to_record_batch().to_pydict()
            columns.pop("rerun.controls.RowId")
            rows += [(chunk.entity_path, chunk.is_static, str(sorted((k, v[i]) for k, v in columns.items())))
                     for i in range(chunk.num_rows)]
        return sorted(rows)

    assert content(tmp_path / "a") == content(tmp_path / "b")


@pytest.mark.parametrize("rollouts, roles", [
    ("centers", {"center", "final"}), ("all", {"policy", "center", "contiguity", "final"}), ("none", set()),
])
def test_record_rollouts_follows_the_option(tmp_path, rollouts, roles):
    sink = RerunSink(tmp_path, rollouts=rollouts)
    assert {r for r in ("policy", "center", "contiguity", "final") if sink.record_rollouts(r)} == roles


def test_unknown_mode_names_the_known_ones(tmp_path):
    with pytest.raises(Exception, match="unknown mode 'sav'; known: save, spawn, connect"):
        RerunSink(tmp_path, mode="sav")


def test_plugin_registers_the_rerun_sink_factory(tmp_path):
    from pgrc_plugins.rerun import plugin

    registered = {}
    plugin.pgrc_register_sinks(lambda name, factory: registered.setdefault(name, factory))
    sink = registered["rerun"](tmp_path, mode="save", rollouts="none")
    assert isinstance(sink, RerunSink) and not sink.record_rollouts("center")
    assert registered["rerun"](tmp_path) is None  # rerun=off (the options' default): no sink


def test_final_reevaluations_follow_the_last_evaluation_and_hide_the_previous_rollout(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    sink = RerunSink(tmp_path / "run")
    info = _run_info(tmp_path / "run")
    sink.open(info)

    def traces(n: int, seed: int) -> list[Trace]:
        return [info.scenario.run([Swing()], PARAMS, np.random.default_rng([seed, r]), record=True)
                for r in range(n)]

    sink.evaluation(_record(0, "center", 0.5), traces(1, 0))
    for strategy, fitness in [("S1", 0.25), ("S1", 0.375), ("S2", 0.125)]:  # the engine's final records
        final = _record(0, "final", fitness) | {"index": None, "session": "final", "strategies": [strategy]}
        sink.evaluation(final, traces(1, 1))
    sink.close({})
    chunks = list(RrdReader(sink.path).stream())
    entities = {c.entity_path for c in chunks}
    assert {"/world/rollouts/1/0/robot/torso", "/world/rollouts/1/1/robot/torso",
            "/world/rollouts/2/0/robot/torso"} <= entities
    finals = _rows(chunks, "learning/fitness/S1/layer1/final")
    assert [(r["evaluation"], r["Scalars:scalars"][0]) for r in finals] == [(1, 0.25), (1, 0.375)]
    (clear,) = _rows(chunks, "world/rollouts/0")
    assert clear["evaluation"] == 1 and "sim_time" not in clear  # hidden on `evaluation` only
    assert clear["Clear:is_recursive"] == [True]


class TinyWorldPlugin:
    """The test world, registered the way any plugin is."""

    from pgrc.hookspecs import hookimpl

    @staticmethod
    @hookimpl
    def pgrc_register_behaviors(register):
        register(Swing)

    @staticmethod
    @hookimpl
    def pgrc_register_scenarios(register):
        register(TinyScenario)


def test_replay_reruns_the_best_strategy_from_results_json(tmp_path, monkeypatch):
    import json

    from pgrc.plugins import load_registry
    from pgrc_plugins.rerun.replay import replay

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "results.json").write_text(json.dumps({
        "algorithm": "pgrc", "seed": 7, "scenario": "tiny",
        "best": {"strategy": "S2", "fitness": 0.5, "params": {"leg.amplitude": 0.9}},
        "strategies": {"S1": {"behaviors": ["swing"], "params": {"leg.amplitude": 0.1}},
                       "S2": {"behaviors": ["swing", "swing"], "params": {"leg.amplitude": 0.9}}},
    }))
    registry = load_registry([TinyWorldPlugin], entry_points=False)
    path = replay(run_dir, seed=3, registry=registry)
    assert path == run_dir / "replay-S2-seed3.rrd"
    chunks = list(RrdReader(path).stream())
    expected = TinyScenario().run([Swing(), Swing()], {"leg": {"amplitude": 0.9}}, np.random.default_rng(3),
                                  record=True).frames
    rows = [r for r in _rows(chunks, "world/rollouts/0/0/robot/leg") if "sim_time" in r]
    assert len(rows) == len(expected.time)  # two phases of 0.4 s at 8 ms
    np.testing.assert_allclose(rows[-1]["Transform3D:translation"][0],
                               expected.xpos[-1, expected.body_names.index("leg")], atol=1e-6)
    assert "/world/field/goal/boxes" in {c.entity_path for c in chunks if c.is_static}
    phases = _rows(chunks, "world/rollouts/0/0/phases")
    assert [r["TextLog:text"][0].split(" ")[0] for r in phases] == ["swing", "swing"]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # the server's file is a plain stream
def _received(path: Path, entity: str) -> bool:
    """Whether the server's --save file already holds a row of ``entity`` (False while unreadable)."""
    try:
        return path.exists() and bool(_rows(list(RrdReader(path).stream()), entity))
    except Exception:  # noqa: BLE001 - a file still being written
        return False


@pytest.mark.slow  # a Rerun server
def test_connect_mode_streams_to_a_running_viewer_server(tmp_path, monkeypatch):
    """A headless ``rerun --port P --save out.rrd`` stands in for the viewer."""
    import signal
    import socket
    import subprocess
    import time

    import rerun_cli

    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    port, out = _free_port(), tmp_path / "received.rrd"
    server = subprocess.Popen([str(Path(rerun_cli.__file__).parent / "rerun"), "--port", str(port), "--save", str(out)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 15
        while socket.socket().connect_ex(("127.0.0.1", port)) != 0:
            assert time.monotonic() < deadline and server.poll() is None, "rerun server did not start"
            time.sleep(0.1)
        _drive(tmp_path / "run", mode="connect", url=f"rerun+http://127.0.0.1:{port}/proxy")
        assert not (tmp_path / "run" / "pgrc.rrd").exists()
        # the SDK's flush returns once the data is sent; the server may still be writing it out
        deadline = time.monotonic() + 20
        while not _received(out, "learning/center/S1/layer1") and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:  # a loaded machine: what it received is already on disk (above)
            server.kill()
            server.wait(timeout=15)
    chunks = list(RrdReader(out).stream())
    (center,) = _rows(chunks, "learning/center/S1/layer1")
    assert center["Scalars:scalars"][0] == 0.625
    assert any(c.entity_path == "/world/rollouts/2/0/robot/leg" for c in chunks)
