"""``SpeedSettings.prefix == "cache"``: an experiment whose approach and control were restored from
a cached snapshot gives bit for bit the trace of one that simulated them (the real MuJoCo world)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from pgrc.params import ParameterSpace, split_groups
from pgrc.presets import strategy_behaviors
from pgrc_plugins.soccer.gait import GAIT_GROUP
from pgrc_plugins.soccer.groups_attack import CONTROL_GROUP, KICK_GROUP
from pgrc_plugins.soccer.scenario import AttackLeft
from pgrc_plugins.soccer.shifted import AttackLeftShifted

pytestmark = pytest.mark.slow  # MuJoCo soccer physics, cached against simulated prefixes

STRATEGIES = strategy_behaviors("soccer")
SPACE = ParameterSpace.from_groups([GAIT_GROUP, CONTROL_GROUP, KICK_GROUP])


def _scenario(cls, prefix: str):
    sc = cls()
    sc.scene = dataclasses.replace(sc.scene, speed=dataclasses.replace(sc.scene.speed, prefix=prefix))
    return sc


def _kicks(n: int, seed: int) -> list[dict]:
    """n parameter sets that differ only in the kick (as an iteration's layer-3 policies do)."""
    rng = np.random.default_rng(seed)
    kick = np.array([name.startswith("kick.") for name in SPACE.names])
    x0 = SPACE.init_unit()
    out = []
    for _ in range(n):
        x = np.where(kick, np.clip(x0 + rng.uniform(-0.1, 0.1, len(x0)), 0, 1), x0)
        out.append(split_groups(SPACE.as_dict(x)))
    return out


def _fingerprint(trace) -> str:
    phases = [(p.behavior, p.outcome, p.start_time, p.end_time, p.data) for p in trace.phases]
    data = {k: v for k, v in trace.data.items() if k != "wall_time"}
    return json.dumps([trace.status, trace.error, trace.sim_time, phases, data], default=repr, sort_keys=True)


@pytest.mark.parametrize("cls,strategy", [(AttackLeft, "S1"), (AttackLeft, "S3"), (AttackLeft, "S4"),
                                          (AttackLeftShifted, "S5")])
def test_a_restored_prefix_gives_the_simulated_trace(cls, strategy):
    chain = STRATEGIES[strategy]
    cached, simulated = _scenario(cls, "cache"), _scenario(cls, "simulate")
    runs = [(p, seed) for seed in (3, 4) for p in _kicks(3, seed)]  # 3 kick policies per seed: 2 restored each
    for params, seed in runs:
        a = cached.run(chain, params, np.random.default_rng(seed))
        b = simulated.run(chain, params, np.random.default_rng(seed))
        assert _fingerprint(a) == _fingerprint(b)
    assert len(cached._prefix_cache) == 2 and not simulated._prefix_cache


def test_other_gait_parameters_or_seeds_are_not_restored():
    sc = _scenario(AttackLeft, "cache")
    chain = STRATEGIES["S4"]
    p = _kicks(1, 0)[0]
    sc.run(chain, p, np.random.default_rng(1))
    q = {g: dict(v) for g, v in p.items()}
    q["gait"][next(iter(q["gait"]))] += 1e-6
    sc.run(chain, q, np.random.default_rng(1))  # another gait: another prefix
    sc.run(chain, p, np.random.default_rng(2))  # another seed: another prefix
    assert len(sc._prefix_cache) == 3
    sc.run(chain, p, np.random.default_rng(1), record=True)  # no frames cached for it: simulated whole
    assert len(sc._prefix_cache) == 3 and list(sc._prefix_cache.values())[-1][1] is not None


def _frames_equal(a, b) -> bool:
    return (a.body_names == b.body_names and np.array_equal(a.time, b.time) and np.array_equal(a.xpos, b.xpos)
            and np.array_equal(a.xquat, b.xquat) and np.array_equal(a.extra["ball"], b.extra["ball"]))


def test_a_recorded_rollout_restored_with_its_frames_is_the_simulated_one():
    """Once a scenario has recorded, the prefixes it caches keep their frames; a recorded experiment
    that restores one gives the frames and the trace of one that simulated everything."""
    chain = STRATEGIES["S4"]
    cached, simulated = _scenario(AttackLeft, "cache"), _scenario(AttackLeft, "simulate")
    kicks = _kicks(3, 7)
    first = cached.run(chain, kicks[0], np.random.default_rng(5), record=True)  # a miss: cached with frames
    policy = cached.run(chain, kicks[1], np.random.default_rng(6))  # unrecorded miss: frames kept for the cache
    assert all(frames is not None for _, frames in cached._prefix_cache.values())
    assert policy.frames is None
    world, restored = cached.world_instance(), []
    restore = world.restore
    world.restore = lambda snap: (restored.append(1), restore(snap))[1]  # count the hits
    for params, seed in [(kicks[2], 5), (kicks[2], 6), (kicks[0], 5)]:  # recorded hits
        a = cached.run(chain, params, np.random.default_rng(seed), record=True)
        b = simulated.run(chain, params, np.random.default_rng(seed), record=True)
        assert _fingerprint(a) == _fingerprint(b) and _frames_equal(a.frames, b.frames)
    assert len(restored) == 3
    b = simulated.run(chain, kicks[0], np.random.default_rng(5), record=True)
    assert _fingerprint(first) == _fingerprint(b) and _frames_equal(first.frames, b.frames)
    assert len(cached._prefix_cache) == 2


def test_a_scenario_pickles_without_its_snapshots():
    import pickle

    sc = _scenario(AttackLeft, "cache")
    sc.run(STRATEGIES["S4"], _kicks(1, 0)[0], np.random.default_rng(1))
    assert len(pickle.loads(pickle.dumps(sc))._prefix_cache) == 0


def test_clearing_the_cache_recycles_its_mjdata_and_changes_no_trace():
    """``clear_prefix_cache`` (bench_world's, between a timed and a recorded run): the next
    experiment simulates its prefix, into a recycled MjData, and gives the same trace."""
    sc, fresh = _scenario(AttackLeft, "cache"), _scenario(AttackLeft, "cache")
    chain, (p,) = STRATEGIES["S4"], _kicks(1, 5)
    first = sc.run(chain, p, np.random.default_rng(6))
    sc.clear_prefix_cache()
    assert not sc._prefix_cache and sc._world._spare_data  # its MjData is kept for the next snapshot
    spare = sc._world._spare_data[-1]
    again = sc.run(chain, p, np.random.default_rng(6))
    assert sc._prefix_cache and list(sc._prefix_cache.values())[0][0][0] is spare
    assert _fingerprint(again) == _fingerprint(first) == _fingerprint(fresh.run(chain, p, np.random.default_rng(6)))
