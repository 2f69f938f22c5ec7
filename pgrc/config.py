"""The configuration schemas: one dataclass per component, inline defaults, a comment per field.

The same dataclasses serve the Python API (build a ``RunConfig`` by hand) and Hydra (they are
registered in Hydra's ConfigStore as the schemas of the ``conf/`` groups, so a misspelled key or a
wrong type fails at composition with its key path). ``validate`` checks what types cannot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

from .errors import ConfigError
from .start import StartConfig


@dataclass
class AlgorithmConfig:
    name: str = "pgrc"  # registered optimizer: pg | pgrc
    eta: float = 3.0  # η: step size in units of ε (paper 3)
    eps: float = 0.1  # ε as a fraction of each parameter's range Δ (paper 0.1)
    policies_factor: float = 0.7  # Λ: p = max(2, round(Λ·k)) policies per iteration (paper 0.7)
    relevance_threshold: Optional[float] = None  # T_r on the unit gradient (paper 0.03); pgrc only
    forgetting: Optional[float] = None  # λ, relevance forgetting factor (paper 0.8); pgrc only
    relevance_warmup: Optional[int] = None  # iterations before relevance may freeze (None: 0 = paper; 3 for evidence)
    relevance_rule: str = "evidence"  # evidence (pgrc's: is there any effect?) | paper (T_r on the unit gradient)
    evidence_threshold: float = 0.5  # evidence rule: freeze when R_j ≤ this (1 = the no-effect level)
    contiguity_threshold: Optional[float] = None  # T_c on C = 1/(1+d), d normalized; None = off


@dataclass
class BudgetConfig:
    factor: float = 10.0  # evaluations per session per layer = factor · k_layer (paper 10)


@dataclass
class EvaluatorConfig:
    name: str = "serial"  # registered evaluator: serial | process
    workers: int = 1  # worker processes (process evaluator)


@dataclass
class FinalConfig:
    repeats: int = 10  # fresh-seed experiments re-evaluating each strategy's best (0 = off)
    candidates: int = 1  # re-evaluate each strategy's best N distinct centers; the best mean is its result


@dataclass
class FaultConfig:
    failure_penalty: float = 0.0  # fitness given to a failed experiment (a fault, NaN, a raise)
    max_failure_rate: float = 0.5  # stop the run when more than this share of experiments failed
    min_experiments: int = 20  # ... counted once at least this many experiments ran


@dataclass
class RerunConfig:
    mode: str = "off"  # off | save | spawn | connect
    rollouts: str = "centers"  # which rollouts to log: none | centers | all
    url: Optional[str] = None  # connect: the viewer's gRPC url (None = rerun's default)


@dataclass
class ScenarioConfig:
    name: str = "synthetic"  # registered scenario: attack_left | synthetic
    options: dict[str, Any] = field(default_factory=dict)  # the scenario's own keys


@dataclass
class FitnessConfig:
    # K_WG, K_BC, K_BK of paper eq. 2: weight per fitness term
    weights: dict[str, float] = field(default_factory=lambda: {"approach": 1.0, "control": 1.0, "kick": 1.0})
    # terms scored at each layer (by layer number, 1-based); empty = the terms of the roles it runs
    layers: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class RunConfig:
    algorithm: AlgorithmConfig = field(default_factory=AlgorithmConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    strategies: dict[str, list[str]] = field(default_factory=dict)  # name -> chain of behaviors
    fitness: FitnessConfig = field(default_factory=FitnessConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    evaluator: EvaluatorConfig = field(default_factory=EvaluatorConfig)
    rerun: RerunConfig = field(default_factory=RerunConfig)
    final: FinalConfig = field(default_factory=FinalConfig)
    faults: FaultConfig = field(default_factory=FaultConfig)
    start: StartConfig = field(default_factory=StartConfig)  # where learning starts (pgrc/start.py)
    seed: int = 0  # run seed: every experiment's seed derives from it
    repeats: int = 2  # experiments per evaluation (paper 2)
    layers: Optional[list[int]] = None  # which layers learn (1-based); None = all, [] = none (start points only)
    # parameters appended to a group that no behavior reads (paper: the 24th kick parameter)
    extra_parameters: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    plugins: list[str] = field(default_factory=list)  # extra plugin modules to import and register
    progress: bool = True  # show the progress display


def _need(cond: bool, key: str, value: Any, valid: str) -> None:
    if not cond:
        raise ConfigError(f"{key}={value!r} is invalid; {valid}")


def validate(cfg: RunConfig) -> None:
    """Check ranges that types cannot express; raise ConfigError naming the key."""
    a = cfg.algorithm
    _need(isinstance(a.eta, (int, float)) and a.eta > 0, "algorithm.eta", a.eta, "must be > 0 (paper 3)")
    _need(0 < a.eps <= 1, "algorithm.eps", a.eps, "must be in (0, 1] (fraction of Δ; paper 0.1)")
    _need(a.policies_factor > 0, "algorithm.policies_factor", a.policies_factor, "must be > 0 (Λ; paper 0.7)")
    if a.relevance_threshold is not None:
        _need(0 <= a.relevance_threshold < 1, "algorithm.relevance_threshold", a.relevance_threshold,
              "must be in [0, 1) (T_r; paper 0.03)")
    if a.forgetting is not None:
        _need(0 < a.forgetting < 1, "algorithm.forgetting", a.forgetting, "must be in (0, 1) (λ; paper 0.8)")
    if a.relevance_warmup is not None:
        _need(a.relevance_warmup >= 0, "algorithm.relevance_warmup", a.relevance_warmup, "must be ≥ 0")
    _need(a.relevance_rule in ("paper", "evidence"), "algorithm.relevance_rule", a.relevance_rule,
          "valid: paper, evidence")
    if a.contiguity_threshold is not None:
        _need(0 < a.contiguity_threshold <= 1, "algorithm.contiguity_threshold", a.contiguity_threshold,
              "must be in (0, 1] (T_c on C = 1/(1+d)) or null to switch contiguity off")
    _need(math.isfinite(cfg.budget.factor) and cfg.budget.factor > 0, "budget.factor", cfg.budget.factor,
          "must be > 0 (evaluations per learned parameter; paper 10)")
    _need(cfg.repeats >= 1, "repeats", cfg.repeats, "must be ≥ 1 (experiments per evaluation; paper 2)")
    _need(cfg.final.repeats >= 0, "final.repeats", cfg.final.repeats, "must be ≥ 0")
    _need(cfg.final.candidates >= 1, "final.candidates", cfg.final.candidates, "must be ≥ 1")
    _need(cfg.evaluator.workers >= 1, "evaluator.workers", cfg.evaluator.workers, "must be ≥ 1")
    _need(cfg.rerun.mode in ("off", "save", "spawn", "connect"), "rerun.mode", cfg.rerun.mode,
          "valid: off, save, spawn, connect")
    _need(cfg.rerun.rollouts in ("none", "centers", "all"), "rerun.rollouts", cfg.rerun.rollouts,
          "valid: none, centers, all")
    _need(0 <= cfg.faults.max_failure_rate <= 1, "faults.max_failure_rate", cfg.faults.max_failure_rate,
          "must be in [0, 1]")
    _need(math.isfinite(cfg.faults.failure_penalty), "faults.failure_penalty", cfg.faults.failure_penalty,
          "must be a finite number")
    _need(bool(cfg.strategies), "strategies", cfg.strategies, "give at least one strategy (name: [behaviors])")
    for name, chain in cfg.strategies.items():
        _need(isinstance(chain, (list, tuple)) and len(chain) > 0, f"strategies.{name}", chain,
              "a strategy is a non-empty list of behavior names")
    for term, w in cfg.fitness.weights.items():
        _need(math.isfinite(w) and w >= 0, f"fitness.weights.{term}", w, "weights must be finite and ≥ 0")
