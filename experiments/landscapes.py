"""A family of 24-dimensional noisy landscapes on which optimizers can be told apart.

Every landscape lives in normalized coordinates x ∈ [0, 1]^24, starts at x0 = 0.5 in every
coordinate, has its optimum fitness f* = 1, and returns, per *evaluation*, the mean of
``experiments`` noisy experiments (the paper's protocol: 2). "Fitness over the optimum" is the
noise-free fitness of a point, f(x)/f* = f(x).

The construction was fixed, and committed, before any optimizer ran on it; it is not tuned to any
algorithm. Everything is drawn from a generator seeded by the landscape's name, so a landscape is
the same on every seed of a benchmark (the seeds vary the optimizer and the noise only).

Shape
    quadratic    f(x) = exp(−(x − x*)ᵀ H (x − x*))
                 separable: H = diag(w); rotated: H = R diag(λ) Rᵀ on the effective block, R a
                 random rotation, λ log-spaced over a condition number of 10. tr H = 16 (the
                 synthetic world's sharpness), whatever the number of effective parameters, so a
                 random step of a given length costs the same on every landscape.
    chained      three groups like a strategy's layers — approach (8), control (4), kick (12):
                 q_g = exp(−(x_g − x*_g)ᵀ diag(w_g) (x_g − x*_g)), Σ w = 16, 8, 16 per group, and
                 f = (q_a + q_c·(0.5 + 0.5·q_a) + q_k·(0.5 + 0.5·q_c)) / 3
                 (a poor approach spoils control, poor control spoils the kick; the synthetic
                 scenario's chaining).
Parameters
    no-effect    w_j = 0 exactly: the fitness never reads x_j (a share of 0, 25 or 50 %).
    weak/strong  of the effective ones, a third are weak (w = 0.25) and two thirds strong (w = 1)
                 before the scaling to tr H; on rotated landscapes every effective one is strong.
Start
    near         x*_j = 0.5 + U(−0.35, 0.35): the synthetic world's spread; f(x0) ≈ 0.5. PG
                 reaches the neighbourhood of the optimum early, and its end is set by noise
                 and by its fixed step length (noise-limited).
    far          x*_j = 0.5 ± U(0.30, 0.45) (random sign): f(x0) ≈ 0.1, the optimum about 1.4
                 (12 effective) to 2 (24 effective) away in normalized units. PG moves
                 η·ε = 0.3 per iteration and has about 13 iterations at 240 evaluations, so its end
                 is set by how many steps it can take and how well they point (step-limited).
Noise (per experiment, additive)
    low          Gaussian, σ = 0.02
    high         Gaussian, σ = 0.06
    heavy        Student t with 2 degrees of freedom, scale 0.02 (infinite variance: occasional
                 wild experiments, like a fall or a lost ball)
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np

from pgrc.commands.bench import Study

STUDY = Study(
    doc="The family of 24-D noisy landscapes the optimizers are told apart on: its ground truth",
    smoke=[], expect="heavy50-far",
)

K = 24  # dimensions unless a landscape says otherwise
SHARPNESS = 16.0  # tr H
NOISE = {"low": ("gauss", 0.02), "high": ("gauss", 0.06), "heavy": ("t2", 0.02)}
CHAIN_GROUPS = (("approach", 8, 16.0), ("control", 4, 8.0), ("kick", 12, 16.0))


@dataclass(frozen=True)
class Landscape:
    """One landscape: its ground truth and its noisy evaluation."""

    name: str
    shape: str  # quadratic | rotated | chained
    start: str  # near | far
    noise: str  # low | high | heavy
    x0: np.ndarray
    optimum: np.ndarray
    weights: np.ndarray  # diagonal weights (diag H for rotated), 0 = no effect
    no_effect: np.ndarray  # bool masks
    weak: np.ndarray
    strong: np.ndarray
    H: np.ndarray | None = None  # full matrix (rotated only)
    groups: tuple = field(default=())  # chained: (slice, weights) per group

    @property
    def k(self) -> int:
        return self.x0.size

    def true(self, X: np.ndarray) -> np.ndarray:
        """Noise-free fitness of points X, shape (m, k) or (k,)."""
        X = np.atleast_2d(np.asarray(X, float))
        D = X - self.optimum
        if self.shape == "rotated":
            return np.exp(-np.einsum("mi,ij,mj->m", D, self.H, D))
        if self.shape == "quadratic":
            return np.exp(-(D**2) @ self.weights)
        qa, qc, qk = (np.exp(-(D[:, sl] ** 2) @ w) for sl, w in self.groups)
        return (qa + qc * (0.5 + 0.5 * qa) + qk * (0.5 + 0.5 * qc)) / 3.0

    def evaluate(self, X: np.ndarray, rng: np.random.Generator, experiments: int = 2) -> np.ndarray:
        """One evaluation per point: the mean of ``experiments`` noisy experiments."""
        f = self.true(X)
        dist, scale = NOISE[self.noise]
        shape = (f.size, experiments)
        n = rng.standard_t(2, size=shape) if dist == "t2" else rng.standard_normal(shape)
        return f + scale * n.mean(axis=1)


def _rng(name: str) -> np.random.Generator:
    return np.random.default_rng([2010, zlib.crc32(name.encode())])


def _roles(rng: np.random.Generator, n: int, no_effect_share: float, with_weak: bool = True):
    """Random no-effect / weak / strong masks over n parameters."""
    perm = rng.permutation(n)
    n_none = int(round(no_effect_share * n))
    none = np.zeros(n, bool)
    none[perm[:n_none]] = True
    eff = perm[n_none:]
    weak = np.zeros(n, bool)
    if with_weak:
        weak[eff[: len(eff) // 3]] = True
    strong = ~none & ~weak
    return none, weak, strong


def _offsets(rng: np.random.Generator, n: int, start: str) -> np.ndarray:
    if start == "near":
        return rng.uniform(-0.35, 0.35, n)
    return rng.choice([-1.0, 1.0], n) * rng.uniform(0.30, 0.45, n)


def make(name: str, shape: str, no_effect_share: float, start: str, noise: str) -> Landscape:
    rng = _rng(name)
    x0 = np.full(K, 0.5)
    if shape == "chained":
        none = np.zeros(K, bool)
        weak = np.zeros(K, bool)
        weights = np.zeros(K)
        groups, lo = [], 0
        for gname, size, total in CHAIN_GROUPS:
            share = no_effect_share * K / CHAIN_GROUPS[2][1] if gname == "kick" else 0.0  # no-effect: kick only
            n, wk, st = _roles(rng, size, share)
            w = np.where(n, 0.0, np.where(wk, 0.25, 1.0))
            w = w * total / w.sum()
            sl = slice(lo, lo + size)
            none[sl], weak[sl], weights[sl] = n, wk, w
            groups.append((sl, w))
            lo += size
        strong = ~none & ~weak
        opt = np.where(none, 0.5, x0 + _offsets(rng, K, start))
        return Landscape(name, shape, start, noise, x0, opt, weights, none, weak, strong, None, tuple(groups))
    none, weak, strong = _roles(rng, K, no_effect_share, with_weak=(shape == "quadratic"))
    opt = np.where(none, 0.5, x0 + _offsets(rng, K, start))
    if shape == "quadratic":
        w = np.where(none, 0.0, np.where(weak, 0.25, 1.0))
        w = w * SHARPNESS / w.sum()
        return Landscape(name, shape, start, noise, x0, opt, w, none, weak, strong)
    eff = np.flatnonzero(~none)
    Q, R = np.linalg.qr(rng.standard_normal((eff.size, eff.size)))
    Q = Q * np.sign(np.diag(R))  # a uniformly random rotation
    lam = np.logspace(0.0, 1.0, eff.size)
    lam = lam * SHARPNESS / lam.sum()
    H = np.zeros((K, K))
    H[np.ix_(eff, eff)] = Q @ np.diag(lam) @ Q.T
    return Landscape(name, shape, start, noise, x0, opt, np.diag(H).copy(), none, weak, strong, H)


# name: (shape, no-effect share, start, noise)
SPECS = {
    "sep0-near": ("quadratic", 0.0, "near", "low"),
    "sep25-near": ("quadratic", 0.25, "near", "low"),
    "sep50-near": ("quadratic", 0.5, "near", "low"),
    "sep0-near-noisy": ("quadratic", 0.0, "near", "high"),
    "sep50-near-noisy": ("quadratic", 0.5, "near", "high"),
    "sep0-far": ("quadratic", 0.0, "far", "low"),
    "sep25-far": ("quadratic", 0.25, "far", "low"),
    "sep50-far": ("quadratic", 0.5, "far", "low"),
    "sep50-far-noisy": ("quadratic", 0.5, "far", "high"),
    "rot0-near": ("rotated", 0.0, "near", "low"),
    "rot50-far": ("rotated", 0.5, "far", "low"),
    "chain25-near": ("chained", 0.25, "near", "low"),
    "chain25-far": ("chained", 0.25, "far", "low"),
    "heavy50-near": ("quadratic", 0.5, "near", "heavy"),
    "heavy50-far": ("quadratic", 0.5, "far", "heavy"),
}


def landscapes(names: list[str] | None = None) -> dict[str, Landscape]:
    """The family, by name (all of it when ``names`` is None)."""
    names = list(SPECS) if names is None else names
    unknown = [n for n in names if n not in SPECS]
    if unknown:
        raise SystemExit(f"unknown landscape(s) {unknown}; valid: {', '.join(SPECS)}")
    return {n: make(n, *SPECS[n]) for n in names}


if __name__ == "__main__":  # the family's ground truth, no optimizer involved
    for n, L in landscapes().items():
        d = np.linalg.norm((L.optimum - L.x0)[~L.no_effect])
        print(f"{n:18s} f(x0)={L.true(L.x0)[0]:.3f}  |x*−x0|={d:.2f}  no-effect {L.no_effect.sum():2d}  "
              f"weak {L.weak.sum():2d}  strong {L.strong.sum():2d}  noise {L.noise}")
