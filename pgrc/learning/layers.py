"""Layered learning over strategy chains: which sessions each layer has, and what they learn.

Layer l (1-based) runs the chain prefix 0..l−1 of every strategy long enough, learns the groups
of behavior l−1 not learned earlier in the chain, and scores the fitness terms of the roles it
runs (or those configured for it). Strategies whose prefixes coincide share one *session*: with
the paper's five strategies, 2 sessions at L1, 3 at L2 and 5 at L3.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SessionPlan:
    """One optimizer run at one layer."""

    id: str  # "L1.0": layer 1, its session 0 (S1..S5 are strategies)
    layer: int  # 1-based
    index: int  # within the layer
    prefix: tuple[str, ...]  # behaviors run
    strategies: list[str]  # the strategies it serves
    learn_groups: list[str]  # parameter groups it learns
    parent: str | None  # the session of the previous layer that seeds it


@dataclass
class LayerPlan:
    layer: int
    sessions: list[SessionPlan] = field(default_factory=list)


def plan_layers(strategies: dict[str, list[str]], groups_of: dict[str, tuple[str, ...]]) -> list[LayerPlan]:
    """Derive layers and sessions from the chains; ``groups_of[behavior]`` = groups it reads."""
    depth = max(len(c) for c in strategies.values())
    layers: list[LayerPlan] = []
    session_of: dict[tuple[str, ...], str] = {}
    for li in range(depth):
        plan = LayerPlan(li + 1)
        by_prefix: dict[tuple[str, ...], SessionPlan] = {}
        for name, chain in strategies.items():
            if len(chain) <= li:
                continue
            prefix = tuple(chain[: li + 1])
            if prefix not in by_prefix:
                earlier = {g for b in prefix[:-1] for g in groups_of[b]}
                learn = [g for g in groups_of[prefix[-1]] if g not in earlier]
                sp = SessionPlan(
                    id=f"L{li + 1}.{len(by_prefix)}",
                    layer=li + 1,
                    index=len(by_prefix),
                    prefix=prefix,
                    strategies=[],
                    learn_groups=learn,
                    parent=session_of.get(prefix[:-1]),
                )
                by_prefix[prefix] = sp
                plan.sessions.append(sp)
            by_prefix[prefix].strategies.append(name)
        for prefix, sp in by_prefix.items():
            session_of[prefix] = sp.id
        layers.append(plan)
    return layers


def space_groups(strategies: dict[str, list[str]], groups_of: dict[str, tuple[str, ...]]) -> list[str]:
    """Every group any strategy reads, in order of first use along the chains, layer by layer."""
    order: list[str] = []
    depth = max(len(c) for c in strategies.values())
    for li in range(depth):
        for chain in strategies.values():
            if len(chain) > li:
                for g in groups_of[chain[li]]:
                    if g not in order:
                        order.append(g)
    return order
