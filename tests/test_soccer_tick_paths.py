"""The soccer world's per-tick shortcuts against the plain computations they replace, bit for bit
(no MuJoCo: the walking engine and the kick player alone; the world's traces are compared in
tests/test_soccer_speed.py and tests/test_prefix_cache.py, and against older code by hand,
docs/reports/speed.md)."""

from __future__ import annotations

import copy
import math
import random

import numpy as np

from pgrc_plugins.soccer.gait import GAIT_PARAMETERS, LATERAL_STRIDE_SCALE, TrotGait, leg_ik
from pgrc_plugins.soccer.kick_motion import KickPlayer


def _reference_strides(gait: TrotGait, vx: float, vy: float, w: float) -> list[list[float]]:
    """``TrotGait.command``'s strides as a loop over the legs (how it was written before unrolling)."""
    clip = lambda v: -1.0 if v < -1.0 else (1.0 if v > 1.0 else float(v))  # noqa: E731
    vx, vy, w = clip(vx), clip(vy), clip(w)
    L = gait.max_stride
    fx, fy, wl = L * vx, L * LATERAL_STRIDE_SCALE * vy, w * L
    strides = [[fx + wl * tx, fy + wl * ty] for tx, ty in gait._turn_dir]
    peak2 = 0.0
    for sx, sy in strides:
        r2 = sx * sx + sy * sy
        if r2 > peak2:
            peak2 = r2
    if peak2 > L * L:
        k = L / math.sqrt(peak2)
        strides = [[sx * k, sy * k] for sx, sy in strides]
    return strides


def test_the_unrolled_walk_command_gives_the_strides_of_the_loop():
    rng = random.Random(0)
    gait = TrotGait()
    for _ in range(300):
        gait.configure({p.name: rng.uniform(p.low, p.high) for p in GAIT_PARAMETERS})
        for _ in range(5):
            cmd = [rng.choice((rng.uniform(-1.3, 1.3), 0.0, 1.0, -1.0)) for _ in range(3)]
            gait.command(*cmd)
            assert gait._stride == _reference_strides(gait, *cmd)


def test_a_copied_gait_steps_on_its_own_and_like_the_original():
    gait = TrotGait()
    gait.command(0.7, -0.3, 0.4)
    for _ in range(40):
        gait.step(0.008)
    twin = copy.deepcopy(gait)
    assert twin.kin is gait.kin  # the constant geometry is shared
    a = [list(gait.step(0.008)) for _ in range(100)]
    b = [list(twin.step(0.008)) for _ in range(100)]
    assert a == b
    assert twin.phase == gait.phase and twin._offset == gait._offset and twin.q is not gait.q


class _Commands:
    """A world that records what a kick player commands."""

    def __init__(self) -> None:
        self.log: list = []

    def set_head(self, *head: float) -> None:
        self.log.append(("head", head))

    def set_joint_targets(self, targets: dict) -> None:
        self.log.append(("legs", tuple(sorted(targets.items()))))


def _player(rng: random.Random) -> KickPlayer:
    keyframes = np.array([[rng.uniform(-1, 1) for _ in range(7)] for _ in range(3)])
    h1, h2 = rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.5)
    times = sorted(rng.uniform(0.0, h1 + h2 + 0.2) for _ in range(rng.randint(0, 3)))
    events = tuple((t, rng.choice((None, rng.uniform(-1, 1))), rng.uniform(-1, 1), None) for t in times)
    return KickPlayer(keyframes, h1, h2, head_events=events)


def _plain_update(player: KickPlayer, world, elapsed: float) -> None:
    """``KickPlayer.update`` without its window of nothing new."""
    player._since, player._until = math.inf, -math.inf
    KickPlayer.update(player, world, elapsed)


def test_the_kick_player_commands_what_it_would_recompute_every_tick():
    rng = random.Random(1)
    for _ in range(200):
        player = _player(rng)
        fast, plain = copy.deepcopy(player), copy.deepcopy(player)
        a, b = _Commands(), _Commands()
        ticks = [k * 0.008 for k in range(130)]
        if rng.random() < 0.3:  # times that go back (not the scenario's, but the player must not care)
            rng.shuffle(ticks)
        # the keyframe and event times themselves, where the commands change
        ticks += [player.hold_1, player.hold_1 + player.hold_2, *(e[0] for e in player.head_events)]
        for t in ticks:
            fast.update(a, t)
            _plain_update(plain, b, t)
        assert a.log == b.log and (fast.stage, fast.event) == (plain.stage, plain.event)


def _plain_step(gait: TrotGait, dt: float) -> list[float]:
    """``TrotGait.step`` as ``_paw`` then ``leg_ik`` per leg (the plain code it inlines)."""
    inc, out = dt / gait.period, []
    for i in range(4):
        old = gait.phase[i]
        new = old + inc
        if new >= 1.0:
            new -= 1.0
        gait.phase[i] = new
        out.extend(leg_ik(gait.kin, i, *gait._paw(i, old, new, dt)))
    return out


def test_the_inlined_trot_step_gives_the_targets_of_paw_and_leg_ik():
    rng = random.Random(2)
    for _ in range(100):
        fast = TrotGait()
        fast.configure({p.name: rng.uniform(p.low, p.high) for p in GAIT_PARAMETERS})
        plain = copy.deepcopy(fast)
        for t in range(160):
            if t % 25 == 0:
                cmd = [rng.uniform(-1.3, 1.3) for _ in range(3)]
                fast.command(*cmd)
                plain.command(*cmd)
            assert list(fast.step(0.008)) == _plain_step(plain, 0.008)
            assert fast._offset == plain._offset and fast._liftoff == plain._liftoff and fast.phase == plain.phase
