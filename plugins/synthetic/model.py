"""The synthetic world: analytic stand-ins for the paper's seven behaviors, no physics.

Each behavior owns a separable quadratic "quality" of the parameter groups it learns, in
normalized coordinates u = (θ − low)/Δ:

    q_b(u) = exp(−Σ_j w_j (u_j − o_bj)²)

with per-parameter weights w_j (strong, weak or exactly 0 — a parameter with *no effect*) and a
per-behavior optimum o_b. Behaviors of the same role have nearby optima (B5 and B6 differ by a
small shift, B7 by a larger one), so strategies that share behaviors have nearby optima.
The three terms chain the way a real attack does — a poor approach spoils control, poor control
spoils the kick:

    approach = q_B1|B2(gait) + n₁
    control  = q_B3|B4(control) · (0.5 + 0.5·q_approach) + n₂
    kick     = q_B5|B6|B7(kick) · (0.5 + 0.5·q_control) + n₃

n_i ~ N(0, noise²) per experiment, every term clipped to [0, 1]. At each behavior's optimum every
term is 1, so the optimal fitness of a strategy is the sum of the weights of the terms scored.
``scenario.Synthetic.measure`` computes a term when its behavior's phase ends (one tick of the
synthetic world on the engine's loop), drawing n_i from the experiment's generator, phase by phase.
"""

from __future__ import annotations

import numpy as np

from pgrc.params import Parameter, ParameterGroup

WORLD = "synthetic"

# (name, low, high, init) — the paper's sizes: Θ_WG 11, Θ_BC 4, Θ_BK 23.
GAIT = [
    ("period", 0.3, 0.8, 0.5), ("ground_fraction", 0.45, 0.75, 0.55), ("stride", 0.02, 0.09, 0.06),
    ("swing_height_front", 0.005, 0.04, 0.015), ("swing_height_rear", 0.005, 0.04, 0.02),
    ("x_offset_front", 0.0, 0.1, 0.05), ("x_offset_rear", -0.06, 0.04, -0.01),
    ("lateral_front", -0.02, 0.04, 0.01), ("lateral_rear", -0.02, 0.04, 0.01),
    ("shoulder_height_front", 0.07, 0.13, 0.10), ("shoulder_height_rear", 0.08, 0.14, 0.11),
]
CONTROL = [
    ("slowdown_distance", 0.05, 0.5, 0.2), ("rotation_gain", 0.1, 3.0, 1.0),
    ("carry_turn_rate", 0.1, 1.0, 0.5), ("chin_tilt", -1.2, 0.0, -0.6),
]
_JOINTS = ["tilt1", "pan", "tilt2", "fl_j1", "fl_j3", "fr_j1", "fr_j3"]
KICK = [(f"k{k}_{j}", -1.5, 1.5, 0.0) for k in (1, 2, 3) for j in _JOINTS] + [
    ("hold_1", 0.02, 0.5, 0.2), ("hold_2", 0.02, 0.5, 0.2),
]

# Weights: 0 = no effect at all; the rest strong (1) or weak (0.25), normalized per group below.
NO_EFFECT = {"gait": {"lateral_front", "lateral_rear"},
             "control": set(),
             "kick": {"k2_fl_j1", "k2_fl_j3", "k2_fr_j1", "k2_fr_j3"}}  # the paper: mid-kick legs
WEAK = {"gait": {"swing_height_rear", "x_offset_rear"},
        "control": {"chin_tilt"},
        "kick": {"k2_pan", "k3_fl_j3", "k3_fr_j3", "hold_2"}}
SPREAD = {"gait": 16.0, "control": 8.0, "kick": 16.0}  # Σ_j w_j: how sharp each group's quality is

BEHAVIORS = {  # name: (role, group it learns, optimum shift seed, shift scale)
    "fast_approach": ("approach", "gait", 0, 0.0),
    "aligning_approach": ("approach", "gait", 0, 0.06),
    "rotational_carry": ("control", "control", 1, 0.0),
    "gradual_reach": ("control", "control", 1, 0.25),
    "head_straight_kick": ("kick", "kick", 2, 0.0),
    "head_spanning_kick": ("kick", "kick", 2, 0.05),
    "lateral_head_kick": ("kick", "kick", 2, 0.35),
}
GROUP_OF_ROLE = {"approach": "gait", "control": "control", "kick": "kick"}
WORLD_SEED = 2010


def groups() -> list[ParameterGroup]:
    def make(name, rows):
        return ParameterGroup(name, WORLD, tuple(Parameter(n, lo, hi, i) for n, lo, hi, i in rows))

    return [make("gait", GAIT), make("control", CONTROL), make("kick", KICK)]


def weights(group: str, names: list[str]) -> np.ndarray:
    w = np.array([0.0 if n in NO_EFFECT[group] else 0.25 if n in WEAK[group] else 1.0 for n in names])
    return w * SPREAD[group] / w.sum()


def optimum(behavior: str, names: list[str], init_u: np.ndarray) -> np.ndarray:
    """o_b: a fixed draw per role (up to ±0.35 from the start), shifted per behavior."""
    role, group, role_seed, scale = BEHAVIORS[behavior]
    rng = np.random.default_rng([WORLD_SEED, role_seed])
    base = init_u + rng.uniform(-0.35, 0.35, size=len(names))
    shift_rng = np.random.default_rng([WORLD_SEED, role_seed, sum(map(ord, behavior))])
    direction = shift_rng.normal(size=len(names))
    base = base + scale * direction / np.linalg.norm(direction) * np.sqrt(len(names)) / 2
    return np.clip(base, 0.05, 0.95)


def quality(u: np.ndarray, w: np.ndarray, o: np.ndarray) -> float:
    return float(np.exp(-np.sum(w * (u - o) ** 2)))
