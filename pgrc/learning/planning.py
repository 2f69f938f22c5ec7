"""Planning a run: everything decided before the first experiment, and every check that can fail.

``make_plan(cfg, registry)`` resolves the plugins (scenario, behaviors, terms, optimizer,
evaluator) and their options, lays out the layers and sessions (``pgrc.learning.layers``), builds the
normalized parameter space with ``extra_parameters``, picks each layer's fitness terms and each
session's budget. Any bad input raises ``ConfigError``/``PluginError`` here, so nothing is
written and no experiment runs.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pgrc import options as opts
from pgrc.config import RunConfig, validate
from pgrc.errors import ConfigError, PluginError
from pgrc.learning.layers import LayerPlan, SessionPlan, plan_layers, space_groups
from pgrc.learning.start import resolve_start
from pgrc.params import Parameter, ParameterGroup, ParameterSpace, split_groups
from pgrc.plugins import Registry


@dataclass
class Plan:
    cfg: RunConfig
    world: str
    scenario_name: str
    scenario_options: dict[str, Any]
    scenario: Any  # the scenario instance (built once here: its Options check the values)
    strategies: dict[str, list[str]]
    behavior_cls: dict[str, type]
    layers: list[LayerPlan]
    space: ParameterSpace
    layer_terms: dict[int, dict[str, float]]
    optimizer_name: str
    optimizer_cls: type
    optimizer_options: Any
    evaluator_name: str
    evaluator_factory: Any
    evaluator_options: dict[str, Any]
    budgets: dict[str, int] = field(default_factory=dict)  # session id -> evaluations
    reserves: dict[str, int] = field(default_factory=dict)  # session id -> evaluations kept for the race
    messages: list[str] = field(default_factory=list)  # notes for the user (e.g. a skipped extra group)
    start: np.ndarray | None = None  # the raw start of every parameter (pgrc.learning.start.resolve_start)
    start_info: dict[str, Any] = field(default_factory=dict)  # what results.json records of it

    @property
    def contiguity(self) -> float | None:
        if not getattr(self.optimizer_cls, "takes_foreign_points", False):
            return None
        return getattr(self.optimizer_options, "contiguity_threshold", None)

    def mask(self, plan: SessionPlan) -> np.ndarray:
        """The parameters a session learns: its groups, if its layer is learned at all."""
        if self.cfg.layers is not None and plan.layer not in self.cfg.layers:
            return np.zeros(len(self.space), bool)
        return np.array([n.split(".", 1)[0] in plan.learn_groups for n in self.space.names])

    def sessions(self) -> list[SessionPlan]:
        return [p for lp in self.layers for p in lp.sessions]

    def make_optimizer(self, x0: np.ndarray, mask: np.ndarray, rng: np.random.Generator) -> Any:
        try:
            return self.optimizer_cls(x0, self.space.eps, mask, rng, self.optimizer_options)
        except (ConfigError, PluginError):
            raise
        except Exception as exc:
            raise PluginError(f"algorithm '{self.optimizer_name}' failed to start: {type(exc).__name__}: {exc}") from None


def make_plan(cfg: RunConfig, registry: Registry) -> Plan:
    validate(cfg)
    # the optimizer and its options
    alg_name, alg_values = opts.split("algorithm", cfg.algorithm)
    opt_cls = registry.optimizers.get(alg_name)
    _check_optimizer(alg_name, opt_cls)
    alg_options = opts.build("algorithm", opts.options_of(opt_cls), alg_values)
    # the evaluator
    ev_name, ev_values = opts.split("evaluator", cfg.evaluator)
    ev_factory = registry.evaluators.get(ev_name)
    ev_opts = opts.options_of(ev_factory)
    if ev_opts is not None:
        ev_values = dataclasses.asdict(opts.build("evaluator", ev_opts, ev_values))
    if hasattr(ev_factory, "preflight"):  # e.g. evaluator=ray: is its cluster reachable at all
        ev_factory.preflight(ev_values)
    _check_sinks(cfg, registry)
    # the scenario
    sc_name, sc_values = opts.split("scenario", cfg.scenario)
    sc_options = dict(sc_values.pop("options", None) or {})
    if sc_values:
        raise ConfigError(f"unknown key 'scenario.{sorted(sc_values)[0]}'; valid keys of scenario: name, options")
    scenario_cls = registry.scenario(sc_name)
    sc_opts_cls = opts.options_of(scenario_cls)
    if sc_opts_cls is not None:
        sc_options = dataclasses.asdict(opts.build("scenario.options", sc_opts_cls, sc_options))
    try:
        scenario = scenario_cls(**sc_options)
    except (ConfigError, PluginError):
        raise
    except TypeError as exc:
        raise ConfigError(f"scenario '{sc_name}': bad option ({exc})") from None
    except Exception as exc:
        raise PluginError(f"scenario '{sc_name}' failed to build: {type(exc).__name__}: {exc}") from None
    world = scenario_cls.world
    # strategies, behaviors, layers
    strategies = {n: list(c) for n, c in cfg.strategies.items()}
    behavior_cls: dict[str, type] = {}
    for name, chain in strategies.items():
        for b in chain:
            try:
                behavior_cls[b] = registry.behavior(b, world)
            except PluginError as exc:
                raise ConfigError(f"strategies.{name}: {exc}") from None
    for name, chain in strategies.items():
        try:
            scenario.check_chain([behavior_cls[b] for b in chain])
        except PluginError as exc:
            raise PluginError(f"strategies.{name}: {exc}") from None
    groups_of = {b: tuple(c.groups) for b, c in behavior_cls.items()}
    layers = plan_layers(strategies, groups_of)
    for layer in cfg.layers or []:
        if not 1 <= layer <= len(layers):
            raise ConfigError(f"layers: {layer} is not a layer of these strategies; valid: 1..{len(layers)}")
    messages: list[str] = []
    groups = _groups(cfg, registry, world, space_groups(strategies, groups_of), messages)
    eps = getattr(alg_options, "eps", 0.1)
    space = ParameterSpace.from_groups(groups, eps)
    _check_world(sc_name, scenario, space, strategies, behavior_cls)
    plan = Plan(cfg, world, sc_name, sc_options, scenario, strategies, behavior_cls, layers, space, {},
                alg_name, opt_cls, alg_options, ev_name, ev_factory, ev_values, messages=messages)
    _check_weights(cfg, registry, world)
    plan.layer_terms = {lp.layer: _terms_for(cfg, registry, world, plan, lp.layer) for lp in layers}
    for layer, terms in plan.layer_terms.items():  # a learned layer's fitness must depend on something
        if (cfg.layers is None or layer in cfg.layers) and not any(w > 0 for w in terms.values()):
            raise ConfigError(f"fitness.weights: every term layer {layer} scores weighs 0 "
                              f"({', '.join(f'{t}={w:g}' for t, w in terms.items()) or 'no terms'}): its fitness is "
                              "the constant 0, with nothing to learn; give one of them a positive weight")
    _budgets(plan)
    plan.start, plan.start_info = resolve_start(cfg.start, space, getattr(scenario, "starts", None), list(strategies))
    return plan


def _check_sinks(cfg: RunConfig, registry: Registry) -> None:
    """Every sink named is installed, and every ``sink_options.NAME`` is for a sink the run
    builds and holds only keys of that sink's ``Options``."""
    for name in cfg.sinks:
        factory = registry.sinks.get(name, hint=" in sinks (is its plugin installed?)")
        if opts.options_of(factory) is not None:  # its options, given or not: their own checks (e.g. the environment)
            key, values = opts.sink_values(cfg, name, factory)
            opts.build(key, opts.options_of(factory), values)
    for name in cfg.sink_options:
        if name not in cfg.sinks:
            raise ConfigError(f"sink_options.{name}: no sink '{name}' in sinks=[{', '.join(cfg.sinks)}]; "
                              "options are for the sinks the run builds")
        factory = registry.sinks.get(name)
        key, values = opts.sink_values(cfg, name, factory)  # rerun.KEY for a sink with a group of its own
        opts.build(key, opts.options_of(factory), values)


def _check_world(name: str, scenario: Any, space: ParameterSpace, strategies: dict[str, list[str]],
                 behavior_cls: dict[str, type]) -> None:
    """The world's own checks, before anything is written: the parameter windows it can realize,
    and one cheap call of each chain at the initial point for the contracts it requires."""
    def guarded(what: str, call: Any) -> None:
        try:
            call()
        except (ConfigError, PluginError) as exc:
            raise PluginError(f"{what}{exc}") from None
        except Exception as exc:
            raise PluginError(f"{what}scenario '{name}' failed to check it: {type(exc).__name__}: {exc}") from None

    guarded("", lambda: scenario.check_parameters(space))
    params = split_groups(space.as_dict(space.init_unit()))
    for sname, chain in strategies.items():
        classes = [behavior_cls[b] for b in chain]
        guarded(f"strategies.{sname}: ", lambda: scenario.check_contract(classes, params))


def _check_optimizer(name: str, cls: Any) -> None:
    from pgrc.optimizers.protocol import Optimizer

    if not (isinstance(cls, type) and issubclass(cls, Optimizer)):
        raise PluginError(f"algorithm '{name}' is {cls!r}, not a subclass of pgrc.optimizers.Optimizer "
                          "(see docs/writing-optimizers.md)")
    missing = sorted(getattr(cls, "__abstractmethods__", ()))
    if missing:
        raise PluginError(f"algorithm '{name}' ({cls.__name__}) does not implement {', '.join(missing)} "
                          "of pgrc.optimizers.Optimizer (see docs/writing-optimizers.md)")


def _groups(cfg: RunConfig, registry: Registry, world: str, names: list[str], messages: list[str]) -> list[ParameterGroup]:
    """The groups the strategies read, with ``extra_parameters`` appended (paper: θ_BK,24)."""
    extra = cfg.extra_parameters
    for g in extra:
        if g not in names:
            if g in registry.groups.names(world):
                messages.append(f"extra_parameters.{g}: no strategy reads group '{g}'; its extra parameters are skipped")
                continue
            raise ConfigError(f"extra_parameters.{g}: no parameter group '{g}' in world '{world}'; "
                              f"groups the strategies read: {', '.join(names)}")
    out = []
    for name in names:
        group = registry.group(name, world)
        if name in extra:
            added = []
            for i, spec in enumerate(extra[name]):
                try:
                    added.append(Parameter(**dict(spec)))
                except TypeError as exc:
                    raise ConfigError(f"extra_parameters.{name}[{i}]: {exc}; keys: name, low, high, init, eps") from None
            try:
                group = ParameterGroup(group.name, group.world, group.parameters + tuple(added), group.doc)
            except ConfigError as exc:
                raise ConfigError(f"extra_parameters.{name}: {exc}") from None
        out.append(group)
    return out


def _check_weights(cfg: RunConfig, registry: Registry, world: str) -> None:
    known = registry.terms.names(world)
    for term in cfg.fitness.weights:
        if term not in known:
            raise ConfigError(f"fitness.weights.{term}: no fitness term '{term}' in world '{world}'; "
                              f"known: {', '.join(known) or '(none)'}")
    for layer, names in cfg.fitness.layers.items():
        for n in names:
            if n not in known:
                raise ConfigError(f"fitness.layers.{layer}: no fitness term '{n}' in world '{world}'; known: {', '.join(known)}")


def _terms_for(cfg: RunConfig, registry: Registry, world: str, plan: Plan, layer: int) -> dict[str, float]:
    names = cfg.fitness.layers.get(str(layer))
    if not names:
        roles = {plan.behavior_cls[b].role for chain in plan.strategies.values() for b in chain[:layer]}
        names = [n for n in registry.terms.names(world) if registry.term(n, world).role in roles]
    for n in names:
        registry.term(n, world)  # unknown term → PluginError with the known ones
    return {n: float(cfg.fitness.weights.get(n, 1.0)) for n in names}


def race_size(cfg: RunConfig) -> int:
    """Distinct points a session races at most: ⁰X, its start, the recommendation, the best centers."""
    return 3 + cfg.selection.candidates


def race_cost(cfg: RunConfig) -> int:
    """Evaluations a session's race needs at ``selection.evaluations`` (given, > 0): every candidate
    that many times (``selection.race=all``), or every candidate screened and the two confirmed."""
    sel = cfg.selection
    if sel.race == "confirm":
        return race_size(cfg) * sel.screen + 2 * sel.evaluations
    return race_size(cfg) * sel.evaluations


#: experiments of each of two candidates the race needs before it can test one against the other
#: (pgrc.learning.race.decide: at least 2 degrees of freedom)
RACE_TESTS_FROM = 3


def _reserve(cfg: RunConfig, budget: int, k: int) -> int:
    """The evaluations of a session's budget kept for its race (before it yields to one iteration)."""
    if not k or cfg.selection.rule != "race":
        return 0
    share = int(cfg.selection.max_share * budget)
    reserve = share if not cfg.selection.evaluations else min(race_cost(cfg), share)
    if cfg.selection.budget is not None:  # the user's cap on the race (an expensive evaluator)
        reserve = min(reserve, int(cfg.selection.budget))
    return reserve


def _budgets(plan: Plan) -> None:
    """budget.factor · k_layer evaluations per session (paper 10·k); the race's share is reserved
    in it; a learned session must afford its start evaluation and one iteration. A session whose
    race cannot test a challenger (it returns its start whatever it learned) is said in one line."""
    cfg = plan.cfg
    race_min = 2 * -(-RACE_TESTS_FROM // cfg.repeats)  # evaluations: two candidates, 3 experiments each
    short: list[tuple[str, int, int, int]] = []  # (session, k, budget, reserve) that cannot race
    lowest = 0.0  # the budget.factor from which every learned session can
    for sp in plan.sessions():
        mask = plan.mask(sp)
        k = int(mask.sum())
        budget = max(1, int(round(cfg.budget.factor * k)))
        plan.budgets[sp.id], plan.reserves[sp.id] = budget, _reserve(cfg, budget, k)
        if not k:
            continue
        probe = plan.make_optimizer(plan.space.init_unit(), mask, np.random.default_rng(0))
        need = 1 + probe.batch_size() + int(bool(probe.evaluates_center))
        reserve = plan.reserves[sp.id] = max(0, min(plan.reserves[sp.id], budget - need))  # the race yields to one iteration
        if budget - reserve < need:
            raise ConfigError(
                f"budget.factor={cfg.budget.factor!r} is too small: session {sp.id} ({k} parameters) gets "
                f"{budget} evaluations ({reserve} kept for selection), one iteration of '{plan.optimizer_name}' "
                f"needs {need}; use budget.factor ≥ {((need + reserve) / k):.2g} or a smaller algorithm batch")
        def room(b: int) -> int:  # what the race has: the budget left after the iterations that fit
            per = need - 1
            return b - 1 - (b - max(0, min(_reserve(cfg, b, k), b - need)) - 1) // per * per
        if cfg.selection.rule == "race" and cfg.selection.confidence > 0 and room(budget) < race_min:
            short.append((sp.id, k, budget, room(budget)))
            b = budget
            while b < 100_000 and room(b) < race_min:
                b += 1
            lowest = max(lowest, b / k)
    if short:
        plan.messages.append(
            f"pgrc: warning: budget.factor={cfg.budget.factor:g} leaves {len(short)} session(s) too few evaluations "
            f"to race their result, e.g. {short[0][0]} ({short[0][1]} parameters): {short[0][2]} evaluations, about "
            f"{short[0][3]} left for its race, which needs {race_min} to test a challenger ({RACE_TESTS_FROM} "
            f"experiments each of two, fewer if earlier ones are reused): they may return their start whatever "
            f"they learn ({', '.join(s[0] for s in short[:6])}{', ...' if len(short) > 6 else ''}); "
            f"budget.factor ≥ {math.ceil(lowest * 10) / 10:g} lets each race")
    _check_race_evaluations(plan)


def _check_race_evaluations(plan: Plan) -> None:
    """``selection.evaluations`` per candidate must fit every learned session's race reserve
    (it is never cut silently)."""
    sel = plan.cfg.selection
    if sel.rule != "race" or not sel.evaluations:
        return
    size = race_size(plan.cfg)
    learned = [sp for sp in plan.sessions() if plan.mask(sp).any()]
    if not learned:
        return
    tight = min(learned, key=lambda sp: plan.reserves[sp.id])
    reserve = plan.reserves[tight.id]
    if race_cost(plan.cfg) > reserve:
        raise ConfigError(
            f"selection.evaluations={sel.evaluations!r} is too many: session {tight.id} races up to {size} "
            f"candidates ({race_cost(plan.cfg)} evaluations, selection.race={sel.race}) but keeps {reserve} of its {plan.budgets[tight.id]} "
            f"evaluations for it (selection.max_share={sel.max_share:g}); valid: 0 (as many as the reserve allows)"
            + _valid_evaluations(sel, size, reserve) + ", or a larger budget.factor")


def _valid_evaluations(sel: Any, size: int, reserve: int) -> str:
    most = (reserve - size * sel.screen) // 2 if sel.race == "confirm" else reserve // size
    return f" or 1..{most}" if most >= 1 else ""
