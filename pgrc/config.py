"""The run configuration: the engine's own keys as dataclasses, the plugins' keys as their ``Options``.

``RunConfig`` holds what the engine owns (budgets, repeats, seeds, fitness weights, final
re-evaluation, faults). The sections that belong to a plugin — ``algorithm`` (an optimizer),
``evaluator``, ``scenario`` and the sinks' options (``sink_options.NAME``) — are plain mappings
(the first three with a ``name``); their keys are the fields of the plugin's ``Options``
dataclass (``pgrc.options``), which Hydra also uses as the schema of the config-group option, so
a misspelled key fails at composition with its key path. ``validate`` checks what types cannot.
A sink may also own a top-level config group (``config_group``: the Rerun plugin's ``rerun``,
``rerun=save``, ``rerun.mode=off``): ``schema(groups)`` is ``RunConfig`` with those keys added,
the schema Hydra composes against (the engine itself names no sink but the journal).

From Python::

    RunConfig(algorithm=AlgorithmConfig("pg", eta=2.0), scenario=ScenarioConfig("synthetic"),
              strategies={"S1": ["fast_approach", "rotational_carry", "head_straight_kick"]})
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Optional

from pgrc.errors import ConfigError
from pgrc.learning.start import StartConfig
from pgrc.options import check_fields, option, section  # noqa: F401 (section lives in options; re-exported)


def AlgorithmConfig(name: str = "pgrc", **options: Any) -> dict[str, Any]:
    """The ``algorithm`` section: an optimizer's name and its options (``Cls.Options`` fields)."""
    return {"name": name, **options}


def EvaluatorConfig(name: str = "serial", **options: Any) -> dict[str, Any]:
    """The ``evaluator`` section: an evaluator's name and its options (e.g. ``workers``)."""
    return {"name": name, **options}


def ScenarioConfig(name: str = "synthetic", options: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """The ``scenario`` section: a scenario's name and its ``options`` (``Cls.Options`` fields)."""
    return {"name": name, "options": dict(options or {})}


@dataclass
class BudgetConfig:
    factor: float = option(10.0, "evaluations per session per layer = factor · k_layer (paper 10)", low=0, high=10000,
                           low_open=True)


@dataclass
class FinalConfig:
    repeats: int = option(10, "fresh-seed experiments re-evaluating each strategy's result (0 = off)", low=0,
                          high=10000, integer=True)
    candidates: int = option(1, "re-evaluate each strategy's best N distinct candidates; the best mean is its result",
                             low=1, high=100, integer=True)
    start: bool = option(True, "also re-evaluate each strategy's start on the same fresh seeds (gain, \"worse than "
                         "start\")")


@dataclass
class SelectionConfig:
    # How a session picks the point it returns (and the next layer starts from):
    #   race: re-evaluate its incumbent (its start, what the layers below handed it), its optimizer's
    #         recommendation and its best centers on fresh seeds inside its budget; a challenger
    #         replaces the incumbent only if it is better at `confidence` (pgrc.learning.race)
    #   best: the best noisy center seen (the paper's "best iterate", Fig. 1 line 38)
    #   recommendation: the optimizer's own recommendation() (pycma's mean, Nevergrad's recommend(),
    #         Optuna's best trial), as the library run alone returns it; no evaluation spent on choosing
    rule: str = option("race", "race: the session's incumbent, recommendation and best centers re-evaluated on the "
                       "same fresh seeds, a challenger wins only at `confidence` | best: the best noisy center seen "
                       "(the paper's best iterate) | recommendation: the optimizer's own recommendation, no "
                       "evaluation spent on it", choices=("race", "best", "recommendation"))
    candidates: int = option(3, "race: the best centers raced, besides the incumbents and the recommendation", low=0,
                             high=100, integer=True)
    race: str = option("confirm", "race: confirm: every candidate screened on `screen` paired evaluations, then the "
                       "leading challenger alone against the incumbent on fresh seeds (one test) | all: every "
                       "candidate on the same seeds, tested together (Bonferroni)", choices=("confirm", "all"))
    screen: int = option(3, "race=confirm: paired evaluations per candidate that pick the challenger to confirm",
                         low=1, high=100, integer=True)
    lookahead: bool = option(False, "race: a session that does not end its chain judges its candidates on whole "
                             "chains (every term; the later behaviors at their start values), so that a lower layer "
                             "returns nothing that spoils what follows")
    incumbent: str = option("start", "race: what a chain's last session must beat — start: its own start (the lower "
                            "layers' result; the hand-over compared it with ⁰X) | chain_start: the chain's start ⁰X",
                            choices=("start", "chain_start"))
    evaluations: int = option(0, "race: fresh evaluations per candidate (race=confirm: of each of the two confirmed; "
                              "0: as many as selection.max_share allows)", low=0, high=100, integer=True)
    max_share: float = option(0.25, "race: at most this share of a session's budget is reserved for it", low=0,
                              high=1, high_open=True)
    budget: Optional[int] = option(None, "race: at most this many evaluations per session's race", low=2,
                                   high=100000, integer=True, none="selection.max_share decides",
                                   valid="must be null (selection.max_share decides) or an integer ≥ 2 (at most "
                                         "100000)")
    # race: count the evaluations of a candidate that no selection looked at (the start's, the
    # hand-over's) as race evaluations instead of repeating them; where a seed cannot be replayed
    # (a robot) it pairs nothing anyway (experiment=robot: true)
    reuse: bool = option(False, "race: count the evaluations of a candidate no selection looked at (the start's, the "
                         "hand-over's) as race evaluations instead of repeating them")
    confidence: float = option(0.95, "race: one-sided confidence a challenger must beat the incumbent at (0: the best "
                               "mean, no test)", low=0, high=1, high_open=True)
    # beyond the paper: a chain's last session starts from ⁰X instead of the previous layers' result
    # when ⁰X is better with evidence on the same fresh seeds (`handover_evaluations` each, the
    # race's test at `confidence`; pgrc.learning.selection). The last session's race, which has ⁰X
    # among its challengers, sees the same
    handover: bool = option(False, "a chain's last session starts from ⁰X instead of the previous layers' result "
                            "when ⁰X is better with evidence on the same fresh seeds")
    handover_evaluations: int = option(6, "evaluations of each of the two starts of the hand-over", low=2, high=100,
                                       integer=True)


@dataclass
class FaultConfig:
    failure_penalty: float = option(0.0, "fitness given to a failed experiment (a fault, NaN, a raise)", low=-1e6,
                                    high=1e6)
    max_failure_rate: float = option(0.5, "stop the run when more than this share of experiments failed", low=0,
                                     high=1)
    min_experiments: int = option(20, "... counted once at least this many experiments ran", low=0, integer=True)


@dataclass
class FitnessConfig:
    # K_WG, K_BC, K_BK of paper eq. 2: weight per fitness term; the scenario's world gives its
    # terms' (Scenario.defaults), a term without one weighs 1
    weights: dict[str, float] = field(default_factory=dict)
    # terms scored at each layer (by layer number, 1-based); empty = the terms of the roles it runs
    layers: dict[str, list[str]] = field(default_factory=dict)
    # layered learning's objective per layer (docs/algorithm.md, "Layers that keep what they learned")
    whole_chain: bool = option(False, "every layer learns and races on its strategies' whole chains, every term "
                               "scored (the later behaviors at their start values, the strategies in turn), not "
                               "on its own terms alone: a walk cannot spoil the kick unseen")


@dataclass
class RunConfig:
    algorithm: Any = field(default_factory=AlgorithmConfig)  # optimizer: {name, <its Options>}
    scenario: Any = field(default_factory=ScenarioConfig)  # {name, options: <its Options>}
    strategies: dict[str, list[str]] = field(default_factory=dict)  # name -> chain of behaviors
    fitness: FitnessConfig = field(default_factory=FitnessConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    evaluator: Any = field(default_factory=EvaluatorConfig)  # {name, <its Options>}
    # built in order; the command line's default (conf/config.yaml) adds the Rerun sink
    sinks: list[str] = field(default_factory=lambda: ["journal", "plots", "progress"])
    sink_options: dict[str, dict[str, Any]] = field(default_factory=dict)  # sinks' options, by sink name
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    final: FinalConfig = field(default_factory=FinalConfig)
    faults: FaultConfig = field(default_factory=FaultConfig)
    start: StartConfig = field(default_factory=StartConfig)  # where learning starts (pgrc/learning/start.py)
    seed: int = 0  # run seed: every experiment's seed derives from it
    repeats: int = 2  # experiments per evaluation (paper 2)
    # common random numbers: the policies, center and contiguity trials of an iteration share their
    # experiments' seeds, so their differences are not drowned by initial-condition noise, and a
    # world may reuse what they share (the soccer world's prefix cache); simulated worlds only.
    # experiment=paper turns it off.
    common_random_numbers: bool = True
    layers: Optional[list[int]] = None  # which layers learn (1-based); None = all, [] = none (start points only)
    # parameters appended to a group that no behavior reads (paper: the 24th kick parameter)
    extra_parameters: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    plugins: list[str] = field(default_factory=list)  # extra plugin modules to import and register
    progress: bool = True  # show the progress display


_SCHEMAS: dict[tuple[str, ...], type] = {}


def schema(groups: tuple[str, ...] | list[str] = ()) -> type:
    """``RunConfig`` with a top-level key for each sink config group in ``groups`` (a mapping, the
    sink's options: ``pgrc.options.sink_values``); ``RunConfig`` itself when there is none. One
    class per set of groups, so configs composed twice have the same type."""
    groups = tuple(sorted(set(groups)))
    if not groups:
        return RunConfig
    if groups not in _SCHEMAS:
        fields = dataclasses.fields(RunConfig)
        clash = [g for g in groups if g in {f.name for f in fields}]
        if clash:
            raise ConfigError(f"a sink's config_group '{clash[0]}' is a key of the run config; name another group")
        cls = dataclasses.make_dataclass(
            "RunConfig", [(g, Any, field(default_factory=dict)) for g in groups], bases=(RunConfig,))
        cls.__module__ = __name__
        cls.__qualname__ = "RunConfig[" + ",".join(groups) + "]"
        _SCHEMAS[groups] = cls
    return _SCHEMAS[groups]


def sink_groups(cfg: RunConfig) -> list[str]:
    """The sink config groups ``cfg``'s schema carries (``schema``)."""
    own = {f.name for f in dataclasses.fields(RunConfig)}
    return [f.name for f in dataclasses.fields(cfg) if f.name not in own]


def as_plain(cfg: RunConfig) -> dict[str, Any]:
    """The config as JSON-ready data (results.json's ``config``)."""
    out = {}
    groups = sink_groups(cfg)
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if f.name in ("algorithm", "scenario", "evaluator") or f.name in groups:
            v = section(v, f.name)
            if f.name == "scenario":
                v["options"] = section(v.get("options") or {}, "scenario.options")
        elif dataclasses.is_dataclass(v):
            v = dataclasses.asdict(v)
        out[f.name] = v
    return out


def _need(cond: bool, key: str, value: Any, valid: str) -> None:
    if not cond:
        raise ConfigError(f"{key}{'' if value == '' else f'={value!r}'} is invalid; {valid}")


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def validate(cfg: RunConfig) -> None:
    """Check the engine's keys: ranges that types cannot express; raise ConfigError naming the key.
    (Plugin sections are checked by their ``Options``, in ``pgrc.options``.)"""
    for key in ("algorithm", "evaluator", "scenario"):
        s = section(getattr(cfg, key), key)
        _need(isinstance(s.get("name"), str) and s["name"], f"{key}.name", s.get("name"), "name a registered plugin")
    # the engine's sections: each field against its bounds (option metadata)
    check_fields(cfg.budget, "budget")
    _need(_int(cfg.repeats) and 1 <= cfg.repeats <= 1000, "repeats", cfg.repeats,
          "must be an integer in [1, 1000] (experiments per evaluation; paper 2)")
    _need(_int(cfg.seed) and 0 <= cfg.seed < 2**63, "seed", cfg.seed, "must be an integer in [0, 2^63)")
    check_fields(cfg.final, "final")
    check_fields(cfg.selection, "selection")
    check_fields(cfg.faults, "faults")
    check_fields(cfg.fitness, "fitness")
    _need(isinstance(cfg.strategies, dict) and bool(cfg.strategies), "strategies", cfg.strategies,
          "give at least one strategy (name: [behaviors]): strategies=NAME (a set or a registered strategy), "
          "'+strategies.S6=[...]'; a world brings its own as Scenario.defaults['strategies']")
    for name, chain in cfg.strategies.items():
        _need(isinstance(chain, (list, tuple)) and len(chain) > 0 and all(isinstance(b, str) for b in chain),
              f"strategies.{name}", chain, "a strategy is a non-empty list of behavior names")
    for term, w in cfg.fitness.weights.items():
        # a positive weight below 1e-6 scales the fitness toward underflow (a race's variance of 1e-600 is 0)
        _need(_num(w) and (w == 0 or 1e-6 <= w <= 1e6), f"fitness.weights.{term}", w,
              "a weight is 0 (the term does not count) or in [1e-6, 1e6]")
    if cfg.layers is not None:
        _need(all(_int(x) for x in cfg.layers), "layers", cfg.layers, "a list of layer numbers (1-based)")
    _need(isinstance(cfg.sinks, (list, tuple)) and all(isinstance(s, str) for s in cfg.sinks), "sinks", cfg.sinks,
          "a list of sink names, e.g. [journal, plots, progress]")
    listed = f"sinks=[{','.join(cfg.sinks)}]"
    twice = sorted({s for s in cfg.sinks if list(cfg.sinks).count(s) > 1})
    _need(not twice, listed, "", f"'{twice[0] if twice else ''}' is listed twice; name each sink once")
    _need("journal" in cfg.sinks, listed, "", "the journal is required (evaluations.jsonl, results.json, "
          "best_params.yaml; pgrc-resume reads it): e.g. sinks=[journal] or [journal,plots,progress]")
