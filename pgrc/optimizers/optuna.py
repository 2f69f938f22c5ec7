"""Optuna's samplers as a pgrc optimizer (``algorithm=optuna algorithm.sampler=tpe|cmaes|random``).

Each session is an Optuna study (in memory) over the session's learned parameters, one
``suggest_float(name, 0, 1)`` each in the normalized box; the other parameters stay at the
session's start. Nothing of the search is pgrc's: each point is a trial of Optuna's ``ask()``,
each score goes back through ``study.tell`` (the study maximizes), and the session's
recommendation is the study's best trial (Optuna has no other: with noise, its luckiest point).
The CMA-ES sampler (it needs the ``cmaes`` package) starts at the session's start, σ0 as a
fraction of each range; TPE samples its first ``n_startup_trials`` at random.

The sampler is seeded from the session's generator: a run is a pure function of its seed (any
evaluator, any number of workers), and ``pgrc-resume`` replays it exactly. Install:
``pip install -e ".[optuna]"``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from pgrc.optimizers.library import LibraryOptimizer
from pgrc.optimizers.protocol import Step, require
from pgrc.options import check_fields, option
from pgrc.params import FRACTION_MIN

SAMPLERS = ("tpe", "cmaes", "random")


class Optuna(LibraryOptimizer):
    """An Optuna sampler (``algorithm.sampler``: tpe, cmaes, random) over the session's learned
    parameters, through Optuna's own ask/tell."""

    name = "optuna"

    @dataclass
    class Options:
        sampler: str = option("tpe", "Optuna's sampler: tpe (TPESampler), cmaes (CmaEsSampler, needs the cmaes "
                              "package), random (RandomSampler)", choices=SAMPLERS)
        batch: int = option(1, "trials asked before they are told (what the evaluator may run at once)", low=1,
                            high=10000, integer=True)
        sigma0: Optional[float] = option(None, "cmaes: the initial step σ0, as a fraction of each parameter's range Δ",
                                         low=FRACTION_MIN, high=1, none="Optuna's default, 1/6 of the range")
        n_startup_trials: Optional[int] = option(None, "tpe, cmaes: the trials sampled at random before the "
                                                 "sampler's own", low=0, high=100000, integer=True,
                                                 none="the sampler's default: tpe 10, cmaes 1")
        multivariate: bool = option(False, "tpe: the multivariate TPE (one density over all parameters)")
        eps: float = option(0.1, "ε as a fraction of Δ (unused by the library; kept for the parameter space's ε "
                            "column, so that a preset's algorithm.eps applies to it too)", low=FRACTION_MIN, high=1)

        def __post_init__(self) -> None:
            check_fields(self, "algorithm")  # each field against its bounds (option metadata)
            require("optuna", "optuna", "algorithm=optuna")
            if self.sampler == "cmaes":
                require("optuna", "cmaes", "algorithm=optuna algorithm.sampler=cmaes")

    def __init__(self, x0: np.ndarray, eps: np.ndarray, learn: np.ndarray, rng: np.random.Generator,
                 options: Any = None, **kwargs: Any) -> None:
        super().__init__(x0, eps, learn, rng, options, **kwargs)
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)  # no line per trial
        self._names = [f"u{j}" for j in self._idx]  # each learned parameter by its index in the space
        seed = int(rng.integers(2**31 - 1))  # the sampler's seed, from the session's generator
        self.study = optuna.create_study(direction="maximize", sampler=self._sampler(optuna, seed))
        self._told = 0  # trials told

    def _sampler(self, optuna: Any, seed: int) -> Any:
        o = self.options
        startup = {} if o.n_startup_trials is None else {"n_startup_trials": int(o.n_startup_trials)}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Optuna's ExperimentalWarning for some arguments
            if o.sampler == "cmaes":
                x0 = {n: float(self.x0[j]) for n, j in zip(self._names, self._idx)}
                sigma = {} if o.sigma0 is None else {"sigma0": float(o.sigma0)}
                return optuna.samplers.CmaEsSampler(x0=x0, seed=seed, warn_independent_sampling=False, **sigma, **startup)
            if o.sampler == "tpe":
                return optuna.samplers.TPESampler(seed=seed, multivariate=bool(o.multivariate),
                                                  warn_independent_sampling=False, **startup)
            return optuna.samplers.RandomSampler(seed=seed)

    def _ask_one(self) -> Any:
        return self.study.ask()

    def _value(self, trial: Any) -> np.ndarray:
        return np.array([trial.suggest_float(n, 0.0, 1.0) for n in self._names])

    def _tell(self, trials: list[Any], points: list[np.ndarray], fitness: np.ndarray) -> Step:
        """Each trial's score through ``study.tell``. A trial's point is Optuna's own, inside the
        box, so it comes back as asked."""
        for x, t, v in zip(points, trials, fitness):
            asked = np.array([t.params[n] for n in self._names])
            if not np.allclose(x[self._idx], asked, atol=1e-12):
                raise ValueError(f"tell() got a point that is not trial {t.number}'s (Optuna is told its own trials)")
            self.study.tell(t, float(v))
        self._told += len(trials)
        return Step(active=self.learn.copy(), info={"best_in_batch": float(fitness.max()),
                                                    "best_so_far": float(self.study.best_value)})

    def recommendation(self) -> np.ndarray:
        """The study's best trial (the session's start before anything was told)."""
        if not self._told:
            return self.x0.copy()
        x = self.x0.copy()
        best = self.study.best_trial.params  # the storage keeps its best trial: no copy of every trial
        for n, j in zip(self._names, self._idx):
            x[j] = float(best[n])
        return x
