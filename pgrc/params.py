"""Parameters, parameter groups and the normalized parameter space optimizers work in."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pgrc.errors import ConfigError


@dataclass(frozen=True)
class Parameter:
    """One tunable number. ``eps`` is the perturbation ε in raw units (default 0.1·Δ)."""

    name: str
    low: float
    high: float
    init: float
    eps: float | None = None
    doc: str = ""

    def __post_init__(self) -> None:
        for key in ("low", "high", "init"):
            v = getattr(self, key)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"parameter '{self.name}': {key}={v!r} must be a finite number")
        if not self.low < self.high:
            raise ConfigError(
                f"parameter '{self.name}': bounds reversed or empty (low={self.low}, high={self.high}); need low < high"
            )
        if not self.low <= self.init <= self.high:
            raise ConfigError(
                f"parameter '{self.name}': init={self.init} outside its bounds [{self.low}, {self.high}]"
            )
        if self.eps is not None and not (0 < self.eps <= self.high - self.low):
            raise ConfigError(
                f"parameter '{self.name}': eps={self.eps} must be in (0, {self.high - self.low}] (its range Δ)"
            )

    @property
    def delta(self) -> float:
        return self.high - self.low


@dataclass(frozen=True)
class ParameterGroup:
    """A named set of parameters that behaviors share (paper Θ_WG, Θ_BC, Θ_BK)."""

    name: str
    world: str
    parameters: tuple[Parameter, ...]
    doc: str = ""

    def __post_init__(self) -> None:
        names = [p.name for p in self.parameters]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigError(f"parameter group '{self.name}': duplicate parameter names {sorted(dup)}")
        if not self.parameters:
            raise ConfigError(f"parameter group '{self.name}' has no parameters")

    def qualified(self) -> list[str]:
        return [f"{self.name}.{p.name}" for p in self.parameters]


#: the smallest share of a parameter's range Δ an optimizer's option may perturb, step or sample by
#: (ε, σ₀, a sampling radius): 0.1 %. Below it a finite difference measures the experiments' noise
#: and rounding rather than the fitness's slope (the paper's ε is 10 %); 1e-300 is lost in the unit
#: coordinates altogether (u + 1e-300 == u).
FRACTION_MIN = 1e-3
#: the smallest multiplier of ε a step may take (η, an adaptive step's floor): a step under 1 % of
#: the perturbation it was measured with does not move the point measurably
STEP_MIN = 0.01


@dataclass
class ParameterSpace:
    """An ordered set of qualified parameters with the map to normalized coordinates.

    u = (θ − low)/Δ ∈ [0, 1]; ε in normalized units is eps/Δ (paper ε_j = 0.1·Δ_j → 0.1).
    """

    names: list[str]
    low: np.ndarray
    high: np.ndarray
    init: np.ndarray
    eps: np.ndarray  # normalized
    _index: dict[str, int] = field(default_factory=dict, repr=False)

    @classmethod
    def from_groups(cls, groups: list[ParameterGroup], eps_fraction: float = 0.1) -> "ParameterSpace":
        if not FRACTION_MIN <= eps_fraction <= 1:
            raise ConfigError(f"algorithm.eps={eps_fraction} must be in [{FRACTION_MIN:g}, 1] (a fraction of each range Δ)")
        names, low, high, init, eps = [], [], [], [], []
        for g in groups:
            for p in g.parameters:
                names.append(f"{g.name}.{p.name}")
                low.append(p.low)
                high.append(p.high)
                init.append(p.init)
                eps.append(p.eps / p.delta if p.eps is not None else eps_fraction)
        return cls(names, np.array(low, float), np.array(high, float), np.array(init, float), np.array(eps, float))

    def __post_init__(self) -> None:
        self._index = {n: i for i, n in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self._index[name]

    def to_unit(self, theta: np.ndarray) -> np.ndarray:
        return (np.asarray(theta, float) - self.low) / (self.high - self.low)

    def to_raw(self, u: np.ndarray) -> np.ndarray:
        return self.low + np.clip(np.asarray(u, float), 0.0, 1.0) * (self.high - self.low)

    def init_unit(self) -> np.ndarray:
        return self.to_unit(self.init)

    def as_dict(self, u: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.to_raw(u))}


def split_groups(values: dict[str, float]) -> dict[str, dict[str, float]]:
    """{"gait.period": 0.5, ...} → {"gait": {"period": 0.5}, ...}."""
    out: dict[str, dict[str, float]] = {}
    for q, v in values.items():
        g, _, n = q.partition(".")
        out.setdefault(g, {})[n] = v
    return out
