"""The optimizer protocol (ask/tell) every optimizer keeps: PG (pg.py), PG-RC (pg_rc.py), CMA-ES
(cmaes.py), random search (random_search.py) and a plugin's own.

Every optimizer works in normalized coordinates u ∈ [0, 1]^n (``pgrc.params.ParameterSpace``) and
knows nothing of strategies, budgets or layers. The learner talks to it only through
:class:`Optimizer`: it asks for a batch of points, has them evaluated, tells the points back with
their scores (``tell(points, fitness)``, as pycma's ``tell(solutions, f)``), tells its center's
score when it asked for its center to be evaluated, tells points it did not ask for (another
session's, contiguity) to an optimizer that takes them, and reads the optimizer's ``center``
(where it stands), ``recommendation()`` (what it would return now) and ``stop_reason``. How an
optimizer plugs in is in docs/writing-optimizers.md.

Symbols (Cherubini et al. 2010, §4):
    ε_j   perturbation of parameter j (``eps``, normalized: paper ε_j = 0.1·Δ_j → 0.1)
    η     step size, in units of ε (paper η = 3): u_j ← u_j + η·ε_j·g_j
    Λ     policies per active parameter: p = max(2, round(Λ·k)) (paper Λ = 0.7)
    T_r   relevance threshold (paper 0.03)
    λ     forgetting factor of the relevance average (paper 0.8)
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Optional

import numpy as np

from pgrc.errors import ConfigError


@dataclass
class Step:
    """What one ``tell`` did, for the journal's ``iterations.jsonl``. Every field is optional:
    an optimizer fills what it has (``None`` = not applicable)."""

    gradient: Optional[np.ndarray] = None  # PG: A_j (raw finite differences, 0 for inactive j)
    direction: Optional[np.ndarray] = None  # PG: g = A/|A| (unit vector, or zeros)
    relevance: Optional[np.ndarray] = None  # PG-RC: R_j (nan where never active)
    active: Optional[np.ndarray] = None  # bool mask of the parameters still learned after this step
    newly_frozen: list[int] = field(default_factory=list)  # indices that left the active set now
    info: dict[str, float] = field(default_factory=dict)  # anything else worth a column (e.g. CMA-ES σ)
    adopted: Optional[int] = None  # kind="foreign": the index of the told point it continues from (None: none)


#: what a ``tell`` holds (its ``kind``): the batch ``ask()`` returned, the optimizer's center (an
#: optimizer that ``evaluates_center``), or points it did not ask for (one that ``takes_foreign_points``)
BATCH, CENTER, FOREIGN = "batch", "center", "foreign"
KINDS = (BATCH, CENTER, FOREIGN)


def check(cond: bool, key: str, value: Any, valid: str) -> None:
    """Raise the one-line ``ConfigError`` of an optimizer option: ``algorithm.<key>=<value> is invalid``."""
    if not cond:
        raise ConfigError(f"algorithm.{key}={value!r} is invalid; {valid}")


def finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def require(extra: str, module: str, what: str) -> Any:
    """Import ``module``, an optional extra's library, or refuse in one line (``ConfigError``) naming
    the extra's install command: for an optimizer's ``Options`` check (Nevergrad, Optuna)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        missing = getattr(exc, "name", None) or module  # a package the library itself imports (optuna 2: cmaes)
        package = f"'{missing}'" + (f" (which {module} imports)" if missing != module else "")
        raise ConfigError(f"{what} needs the Python package {package}, which is not installed; install it with: "
                          f'pip install -e ".[{extra}]"') from None


def told(points: Any, fitness: Any, kind: str = BATCH, n: Optional[int] = None) -> tuple[list[np.ndarray], np.ndarray]:
    """What a ``tell`` got, checked: the points as float arrays and the fitness as a float array, as
    many of each (``n`` if given), every fitness finite, ``kind`` one of ``KINDS``; a ``ValueError``
    in one line otherwise. For an optimizer's ``tell`` (pgrc's own use it)."""
    if kind not in KINDS:
        raise ValueError(f"tell(kind={kind!r}): kind is one of {', '.join(KINDS)}")
    pts = [np.asarray(x, float) for x in points]
    f = np.asarray(fitness, float).reshape(-1)
    if len(pts) != f.size or (n is not None and f.size != n):
        need = f"{n} point{'s' * (n != 1)}" if n is not None else "one fitness value per point"
        raise ValueError(f"tell(kind={kind!r}) needs {need}; got {len(pts)} points and {f.size} fitness values")
    if not np.all(np.isfinite(f)):
        raise ValueError("tell() got a non-finite fitness; the evaluator must replace it by its penalty")
    return pts, f


class Optimizer(abc.ABC):
    """The ask/tell protocol between the learner and an optimizer.

    The learner builds one optimizer per session: ``Cls(x0, eps, learn, rng, options)`` with

    :param x0: start point, normalized, shape (n,).
    :param eps: per-parameter perturbation ε_j, normalized (the parameters' own ε or
        ``algorithm.eps``·Δ); optimizers may use it as a scale.
    :param learn: bool mask of the parameters this session learns; the others must stay at x0.
    :param rng: the only source of randomness (seeded per run, layer and session).
    :param options: an instance of ``Cls.Options`` (a dataclass: the ``algorithm.*`` keys).

    Each iteration the learner calls ``ask()`` once, evaluates every point (each counts one
    evaluation against the session's budget) and tells them back:

    - ``tell(points, fitness)``: the batch ``ask()`` returned (as the learner clipped it to the box:
      normalized, in order) and the scores (higher is better): the optimizer's update step;
    - ``tell([center], [f], kind="center")``, if ``evaluates_center``: ``center`` was evaluated once
      more (counted too; the learning curve), and this is its score;
    - ``tell(points, fitness, kind="foreign")``, if ``takes_foreign_points`` and contiguity is on:
      points it did not ask for (another session's learned values on its own inherited ones) and
      their scores; it continues from the best one that beats its center's score, if any, and says
      which in ``Step.adopted``.

    The ``kind`` keyword says which (``BATCH``, ``CENTER``, ``FOREIGN``); the learner gives it only
    for the last two, so an optimizer with neither capability may define ``tell(points, fitness)``.
    Every ``tell`` returns a ``Step``: the batch's is the journal's, the others say ``adopted``.
    Before asking the learner checks ``stop_reason`` and that ``batch_size() + evaluates_center``
    evaluations fit in the budget left.
    """

    #: the ``algorithm.name`` it is registered under (set by the class)
    name: ClassVar[str] = ""

    @dataclass
    class Options:
        """The optimizer's ``algorithm.*`` keys, with their defaults (none here)."""

    #: True: the learner evaluates (and counts) ``center`` after every batch's ``tell`` (PG, Fig. 1
    #: line 23) and tells it the score: ``tell([center], [f], kind="center")``.
    #: False: nothing more is evaluated, and the iteration's ``center_fitness`` (the learning curve,
    #: pgrc-compare's "to target") is the best fitness among the points it asked for.
    evaluates_center: ClassVar[bool] = False
    #: True: the learner may tell it points it did not ask for, ``tell(points, fitness, kind="foreign")``:
    #: contiguity's trials (PG, PG-RC; Fig. 1 lines 24–34), when its options' ``contiguity_threshold``
    #: is set. It continues from the best told point that beats its center's fitness (``Step.adopted``).
    takes_foreign_points: ClassVar[bool] = False
    #: the T_c of contiguity for this optimizer (None: no contiguity); PG-RC reads it from its options
    contiguity_threshold: Optional[float] = None
    #: what the learner may tell it of parameters with no effect (``exclude``/``include``):
    #: "unread" (no experiment of the session read them), "inert" (under common random numbers, a
    #: perturbation changed no paired experiment), "transfer" (the frozen set of ``start.from=RUN_DIR``).
    #: Empty: nothing (PG, CMA-ES); PG-RC with pgrc's rule: its options' choice.
    exact_relevance: frozenset[str] = frozenset()
    #: the evaluations the learner plans to give it: its session's budget less the start's
    #: evaluation and the race's reserve (at most: a hand-over spends some first); set after it is
    #: built, before the first ``ask()``. None: not known (built outside a session). An optimizer
    #: that plans for a budget reads it (Nevergrad's NGOpt); the learner stops it at its budget anyway.
    budget: Optional[int] = None

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        if options is None:  # keywords: the Python API's shorthand for the options
            from pgrc.options import build

            options = build("algorithm", type(self).Options, kwargs)
        elif kwargs:
            raise TypeError("give the options either as an Options instance or as keywords, not both")
        self.options = options
        self.x0 = np.clip(np.asarray(x0, float).copy(), 0.0, 1.0)
        self.eps = np.asarray(eps, float)
        self.learn = np.asarray(learn, bool).copy()
        self.rng = rng
        self.iteration = 0

    # -- what every optimizer implements -----------------------------------------------------

    @abc.abstractmethod
    def batch_size(self) -> int:
        """How many points the next ``ask()`` returns (0 when there is nothing left to ask)."""

    @abc.abstractmethod
    def ask(self) -> list[np.ndarray]:
        """The next batch of points to evaluate, normalized, each of shape (n,), inside [0, 1]."""

    @abc.abstractmethod
    def tell(self, points: list[np.ndarray], fitness: list[float] | np.ndarray, kind: str = BATCH) -> Step:
        """Evaluated points, normalized, and their scores in the same order (finite; failures arrive
        as the penalty): ``kind`` = ``"batch"`` the points ``ask()`` returned, ``"center"`` its
        center (one point), ``"foreign"`` points it did not ask for (see the class docstring)."""

    @property
    @abc.abstractmethod
    def center(self) -> np.ndarray:
        """Where the optimizer stands now (PG: its current point; CMA-ES: its mean)."""

    # -- what has a sensible default ---------------------------------------------------------

    def recommendation(self) -> np.ndarray:
        """The point the optimizer would return now (default: ``center``)."""
        return self.center

    @property
    def active(self) -> np.ndarray:
        """Bool mask of the parameters still being learned (default: the session's mask)."""
        return self.learn

    @property
    def stop_reason(self) -> str:
        """Why the optimizer has nothing more to do ("" while it runs)."""
        return ""

    def exclude(self, indices: list[int]) -> None:
        """Stop learning these parameters: the learner knows they have no effect (``exact_relevance``)."""
        raise NotImplementedError(f"optimizer '{self.name}' takes no exact relevance")

    def include(self, indices: list[int]) -> None:
        """Learn these excluded parameters again (read after all, or come into effect)."""
        raise NotImplementedError(f"optimizer '{self.name}' takes no exact relevance")

    def state(self) -> dict[str, Any]:
        """A snapshot to continue from later, for the user's own tools: pgrc never calls it (resume
        rebuilds the optimizer and replays the journal). The instance's attributes, generator
        included, pickled now, so later in-place changes do not leak into it."""
        import pickle

        return {"pickle": pickle.dumps(self.__dict__)}

    def restore(self, state: dict[str, Any]) -> None:
        """Go back to a ``state()``: the optimizer then asks exactly what it asked after it."""
        import pickle

        self.__dict__.update(pickle.loads(state["pickle"]))


