"""Resuming a run in its own directory: replay of the journal (docs/resume.md).

The learner is deterministic for a config and a seed: every experiment's seed derives from its
coordinates and every optimizer draws from a generator seeded from the run seed. So a run is
continued by running it again from the start, with an evaluator that answers each experiment
already in ``evaluations.jsonl`` with its recorded outcome (keyed by the experiment's seed and
parameters) and runs only the new ones. The journal sink then appends only the records beyond
those the files already hold. Nothing else is kept: no optimizer state to save or to get wrong.

Files: ``run.json`` (written when a run starts) holds the config, the provenance and one entry
per resume; ``pgrc-resume RUN_DIR`` reads it back (or ``.hydra/config.yaml`` for runs that
predate it).
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from pgrc.errors import ConfigError, PgrcError
from pgrc.evaluation.experiment import Job, Outcome
from pgrc.runs import runfiles

SNAPSHOT = "run.json"
JOURNAL = "evaluations.jsonl"
ITERATIONS = "iterations.jsonl"
RESULTS = "results.json"
#: files whose presence means a directory holds a run
RUN_FILES = (SNAPSHOT, JOURNAL, ITERATIONS, RESULTS)
#: keys a resume may change: they change how, not what, is computed
RESUME_KEYS = ("evaluator.", "progress")  # and evaluator=NAME, each sink's own group (load_config)


class ResumeError(PgrcError):
    """A run that cannot be resumed: no snapshot, or its replay no longer matches its journal."""


# -- the journal -------------------------------------------------------------------------------


def read_prefix(path: str | Path) -> tuple[list[dict[str, Any]], int]:
    """The records of a journal file up to a torn last line (a kill -9 can leave one half
    written), and their size in bytes; an edited line is refused (``journal.read_chain``)."""
    from pgrc.runs.journal import read_chain

    records, size, _ = read_chain(path)
    return records, size


def truncate_to_prefix(path: str | Path) -> int:
    """Cut a journal file after its last whole record; return the number of records kept."""
    records, size = read_prefix(path)
    path = Path(path)
    if path.exists() and path.stat().st_size != size:
        runfiles.truncate(path, size)
    return len(records)


def holds_run(run_dir: str | Path) -> bool:
    run_dir = Path(run_dir)
    return any(os.path.lexists(run_dir / f) for f in RUN_FILES)  # a dangling link counts too


def refusal(run_dir: str | Path) -> str:
    return (f"run directory {run_dir} already holds a run; continue it with 'pgrc-resume {run_dir}', "
            f"or give a fresh directory (hydra.run.dir=...)")


def refuse_used_dir(run_dir: str | Path) -> None:
    runfiles.refuse_busy(run_dir, "give another directory (hydra.run.dir=...)")  # a live run: say whose
    if holds_run(run_dir):
        raise ConfigError(refusal(run_dir))


# -- outcomes from the journal -----------------------------------------------------------------


@dataclass
class CachedOutcome(Outcome):
    """An outcome read back from the journal: its record is the journal's, byte for byte."""

    stored: dict[str, Any] = field(default_factory=dict, repr=False)

    def record(self) -> dict[str, Any]:
        return dict(self.stored)


def _key(seed: int, params: dict[str, float]) -> tuple[int, str]:
    return int(seed), json.dumps({k: float(v) for k, v in params.items()}, sort_keys=True)


def _outcome(e: dict[str, Any], failure_penalty: float) -> CachedOutcome:
    fitness = e.get("fitness")
    return CachedOutcome(int(e["seed"]), failure_penalty if fitness is None else float(fitness),
                         dict(e.get("terms") or {}), float(e.get("sim_time") or 0.0),
                         float(e.get("wall_time") or 0.0), str(e.get("status", "ok")), str(e.get("error", "")),
                         None, unread=tuple(e["unread"]) if isinstance(e.get("unread"), list) else None, stored=e)


class ReplayEvaluator:
    """Wraps a run's evaluator: experiments in the journal come back from it, the others run.

    The journal is a prefix of the run (records are written in the learner's order), so the
    replayed experiments must come first: a new experiment while journaled ones are still
    unused means the replay diverged (the code or the plugins changed), and the resume stops
    before writing anything.

    It also numbers every experiment of the run in order (the ids the manual evaluator shows)
    and stops the workers at once when the run is interrupted.
    """

    def __init__(self, inner: Any, records: list[dict[str, Any]] = (), failure_penalty: float = 0.0,
                 context: dict[str, Any] | None = None) -> None:
        self.inner = inner
        self.cache: dict[tuple[int, str], list[CachedOutcome]] = {}
        self.left = 0
        for rec in records:
            for e in rec.get("experiments") or []:
                self.cache.setdefault(_key(e["seed"], rec["params"]), []).append(_outcome(e, failure_penalty))
                self.left += 1
        self.replayed = 0
        self.ran = 0
        self.number = 0  # experiments asked so far
        if context is not None and hasattr(inner, "attach"):
            inner.attach(context)

    def run(self, jobs: Sequence[Job]) -> list[Outcome]:
        out: list[Outcome | None] = [None] * len(jobs)
        fresh, numbers = [], []
        for i, job in enumerate(jobs):
            hit = self.cache.get(_key(job.seed, job.params))
            if hit:
                if fresh:
                    self._diverged(job)
                out[i] = hit.pop(0)
                self.left -= 1
                self.replayed += 1
            else:
                if self.left > 0:
                    self._diverged(job)
                fresh.append(i)
                numbers.append(self.number + i)
        self.number += len(jobs)
        if fresh:
            batch = [jobs[i] for i in fresh]
            if hasattr(self.inner, "run_numbered"):
                results = self.inner.run_numbered(batch, numbers)
            else:
                results = self.inner.run(batch)
            for i, o in zip(fresh, results):
                out[i] = o
            self.ran += len(fresh)
        return out  # type: ignore[return-value]

    def _diverged(self, job: Job) -> None:
        raise ResumeError(
            f"the replay diverged from the journal at experiment {self.number + 1} (seed {job.seed}, "
            f"{' › '.join(job.chain)}): the code, the plugins or the config changed since the run started; "
            f"{self.left} journaled experiments were not asked again. Start a fresh run instead")

    def close(self) -> None:
        from pgrc.runs import interrupt

        if interrupt.received():
            interrupt.stop_workers()
        self.inner.close()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


# -- the run's snapshot ------------------------------------------------------------------------


@dataclass
class RunState:
    """What ``pgrc.api.run`` needs to start or to continue a run in ``run_dir``."""

    run_dir: Path
    resume: bool = False
    records: list[dict[str, Any]] = field(default_factory=list)  # evaluations.jsonl, whole lines
    iterations: int = 0  # whole lines of iterations.jsonl
    provenance: dict[str, Any] = field(default_factory=dict)
    resumes: list[dict[str, Any]] = field(default_factory=list)
    claimed: bool = False  # the lock on run_dir was taken for this run (``release`` gives it up)

    def release(self) -> None:
        if self.claimed:
            runfiles.release(self.run_dir)
            self.claimed = False

    @property
    def evaluations(self) -> int:
        return len(self.records)

    def results_provenance(self) -> dict[str, Any]:
        return {**self.provenance, "resumes": list(self.resumes)}


def prepare(cfg: Any, run_dir: str | Path, resume: bool = False) -> RunState:
    """Claim the run directory (``runfiles.claim_fresh``: created here, its lock held; a used one
    refused) or, resuming, take its lock (``runfiles.claim_existing``) and read what a resume
    needs. Nothing but the directory and its lock file is written."""
    from pgrc.runs import provenance

    run_dir = Path(run_dir)
    if not resume:
        refuse_used_dir(run_dir)
        claimed = runfiles.claim_fresh(run_dir)
        return RunState(run_dir, False, provenance=provenance.collect(), claimed=claimed)
    claimed = runfiles.claim_existing(run_dir)
    try:
        snap = read_snapshot(run_dir)
        state = RunState(run_dir, True, claimed=claimed)
        state.records, _ = read_prefix(run_dir / JOURNAL)
        state.iterations = len(read_prefix(run_dir / ITERATIONS)[0])
    except BaseException:
        if claimed:
            runfiles.release(run_dir)
        raise
    state.provenance = snap.get("provenance") or {}
    state.resumes = list(snap.get("resumes") or [])
    me = provenance.collect()
    state.resumes.append({"command": me["command"], "started": me["started"], "evaluations_in_journal":
                          state.evaluations, "versions": me["versions"], "git": me["git"]})
    return state


def write_snapshot(cfg: Any, state: RunState) -> None:
    """run.json: the config, the provenance, the resumes (written atomically)."""
    state.run_dir.mkdir(parents=True, exist_ok=True)
    body = {"format": SNAPSHOT_FORMAT, "config": dataclasses.asdict(cfg), "provenance": state.provenance,
            "resumes": state.resumes}
    # infinities stay (Python's json writes and reads them; e.g. evaluator.wait_s=inf)
    runfiles.write_atomic(state.run_dir / SNAPSHOT, json.dumps(body, allow_nan=True, default=str) + "\n")


def _interpolation(node: Any, where: str = "") -> str | None:
    """The first value of a run file that OmegaConf would resolve (``${...}``), as ``key=value``."""
    if isinstance(node, dict):
        for k, v in node.items():
            found = _interpolation(v, f"{where}.{k}" if where else str(k))
            if found:
                return found
    elif isinstance(node, list):
        for i, v in enumerate(node):
            found = _interpolation(v, f"{where}[{i}]")
            if found:
                return found
    elif isinstance(node, str) and "${" in node:
        return f"{where}={node!r}"
    return None


def read_snapshot(run_dir: str | Path) -> dict[str, Any]:
    """run.json as data: nothing in it is resolved (a run writes its config resolved, so a
    ``${...}`` in it was put there by hand and is refused), no link in the directory followed."""
    run_dir = Path(run_dir)
    runfiles.check_run_dir(run_dir)
    path = run_dir / SNAPSHOT
    raw: Any = None
    if path.exists():
        try:
            body = runfiles.read_json(path)
        except (ValueError, UnicodeDecodeError) as exc:
            raise ResumeError(f"{path}: unreadable ({exc})") from None
        if not isinstance(body, dict) or not isinstance(body.get("config"), dict):
            raise ResumeError(f"{path}: not a pgrc run file (no config object)")
        raw = body
    else:
        hydra_cfg = run_dir / ".hydra" / "config.yaml"
        if hydra_cfg.exists():
            from omegaconf import OmegaConf

            try:
                config = OmegaConf.to_container(OmegaConf.create(runfiles.read_text(hydra_cfg)), resolve=False)
            except (ValueError, UnicodeDecodeError, RecursionError) as exc:
                raise ResumeError(f"{hydra_cfg}: unreadable ({' '.join(str(exc).split())[:200]})") from None
            except Exception as exc:  # YAML's own errors
                raise ResumeError(f"{hydra_cfg}: not valid YAML ({' '.join(str(exc).split())[:200]})") from None
            if not isinstance(config, dict):
                raise ResumeError(f"{hydra_cfg}: not a pgrc config")
            config.pop("hydra", None)
            raw, path = {"config": config}, hydra_cfg
    if raw is not None:
        found = _interpolation(raw["config"])
        if found:
            raise ResumeError(f"{path}: {found} is an interpolation; a run file is data and pgrc resolves nothing "
                              f"in it (a run writes its config resolved: this value was edited in)")
        return raw
    raise ResumeError(f"{run_dir} holds no pgrc run to resume (no {SNAPSHOT}, no .hydra/config.yaml)")


def load_config(run_dir: str | Path, overrides: Sequence[str] = ()) -> Any:
    """The ``RunConfig`` a run was started with, with the allowed ``overrides`` (evaluator=NAME and
    evaluator.*, the sinks' own groups — rerun.* —, progress: they change how the rest is computed,
    not what; ``_evaluator_change``). The
    top-level keys that are not the engine's are the sinks' groups the run had (``pgrc.config.schema``;
    ``check_resumable`` refuses one that no installed sink owns)."""
    import dataclasses

    from omegaconf import OmegaConf

    from pgrc.config import RunConfig, schema

    raw = read_snapshot(run_dir)["config"]
    own = {f.name for f in dataclasses.fields(RunConfig)}
    groups = [k for k in raw if k not in own] if isinstance(raw, dict) else []
    allowed = (*RESUME_KEYS, *(f"{g}." for g in groups))
    bad = [o for o in overrides if "=" not in o or not (o.split("=", 1)[0] == "evaluator"
                                                         or o.split("=", 1)[0].startswith(allowed))]
    if bad:
        raise ConfigError(f"override {bad[0]!r} is not allowed; a resume may change only evaluator=NAME, "
                          f"evaluator.*, {''.join(g + '.*, ' for g in groups)}and progress (anything else would change "
                          "the results)")
    raw, overrides = _evaluator_change(raw, list(overrides))
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema(groups)), raw, OmegaConf.from_dotlist(list(overrides)))
        return OmegaConf.to_object(merged)
    except Exception as exc:
        raise ResumeError(f"{run_dir}: its config no longer composes ({str(exc).splitlines()[0]})") from None


#: evaluators whose outcomes are not the simulation's: a resume does not switch to or from them
SCORED_BY_HAND = ("manual",)


def _evaluator_change(raw: dict[str, Any], overrides: list[str]) -> tuple[dict[str, Any], list[str]]:
    """``evaluator=NAME`` (or ``evaluator.name=NAME``) on a resume: where the rest of the experiments
    run. Every experiment's outcome depends on its seed and parameters only, so serial, process and
    Ray workers give the same results; the new evaluator starts from its own defaults, with the
    ``evaluator.*`` overrides given. A switch to or from a person scoring the experiments
    (``manual``) is refused: their scores are not the simulation's."""
    old = raw.get("evaluator") if isinstance(raw.get("evaluator"), dict) else {}
    new = None
    rest = []
    for o in overrides:
        key, _, value = o.partition("=")
        if key in ("evaluator", "evaluator.name"):
            new = value.strip()
        else:
            rest.append(o)
    if new is None or new == old.get("name"):
        return raw, rest
    for name in (old.get("name"), new):
        if name in SCORED_BY_HAND:
            raise ConfigError(f"evaluator={new}: this run's experiments were run by evaluator={old.get('name')}; a "
                              f"resume may change where experiments run (serial, process, ray), not who scores them "
                              f"(a person's scores are not the simulation's): start a fresh run")
    return {**raw, "evaluator": {"name": new}}, rest


def trusted_names(cfg: Any) -> list[str]:
    """What a run file makes pgrc trust when the run continues: plugin modules it will import
    (code), a Ray cluster it will connect to. Said before either happens."""
    lines = []
    if cfg.plugins:
        lines.append(f"run.json names plugin modules {', '.join(map(str, cfg.plugins))}: importing them (they are code; "
                     f"resume only runs whose plugins you trust)")
    evaluator = cfg.evaluator if isinstance(cfg.evaluator, dict) else {}
    if evaluator.get("name") == "ray" and evaluator.get("address", "local") != "local":
        lines.append(f"run.json names the Ray cluster at {evaluator['address']}: connecting to it "
                     f"(pgrc-resume RUN evaluator.address=local to stay on this machine)")
    return lines


#: the run.json format this pgrc writes and reads (2: sessions are named L<layer>.<n>, "L3.0";
#: format 1 named them L<layer>.S<n>, which read like the strategies S1..S5)
SNAPSHOT_FORMAT = 2


def check_resumable(run_dir: Path, cfg: Any) -> tuple[Any, Any]:
    """Before a word is said about replaying: ``run_dir`` holds a pgrc run (a run file or a
    journal, not only ``.hydra/``), in a format and from a pgrc version this one can continue, and
    its config still plans (``pgrc.learning.planning``: unknown keys, bad values, plugins, start).
    Returns the registry and the plan, which the continued run goes on with."""
    from pgrc import __version__
    from pgrc.config import sink_groups
    from pgrc.evaluation.experiment import import_plugins
    from pgrc.learning.planning import make_plan
    from pgrc.options import sink_group
    from pgrc.plugins import load_registry

    if not (run_dir / SNAPSHOT).is_file() and not (run_dir / JOURNAL).is_file():
        raise ResumeError(f"{run_dir}: not a pgrc run (no {SNAPSHOT}, no {JOURNAL}); nothing to continue — "
                          "start a run with pgrc hydra.run.dir=...")
    snap = read_snapshot(run_dir)
    if "format" in snap and snap["format"] != SNAPSHOT_FORMAT:
        raise ResumeError(f"{run_dir / SNAPSHOT}: format {snap['format']!r} is not one this pgrc {__version__} "
                          f"reads (format {SNAPSHOT_FORMAT}); resume it with the pgrc that wrote it")
    made = ((snap.get("provenance") or {}).get("versions") or {}).get("pgrc")
    if made is not None and _newer(str(made), __version__):
        raise ResumeError(f"{run_dir / SNAPSHOT}: the run was made by pgrc {made}, newer than this pgrc "
                          f"{__version__}; resume it with pgrc {made} or later")
    registry = load_registry(import_plugins(cfg.plugins))
    owned = sorted({g for _, _, factory, _ in registry.sinks.items() if (g := sink_group(factory))})
    for key in sink_groups(cfg):
        if key not in owned:
            raise ResumeError(f"{run_dir / SNAPSHOT}: unknown key '{key}' in its config (neither the engine's nor a "
                              f"config group of an installed sink: {', '.join(owned) or 'none'})")
    return registry, make_plan(cfg, registry)


def _newer(version: str, than: str) -> bool:
    from packaging.version import InvalidVersion, Version

    try:
        return Version(version) > Version(than)
    except InvalidVersion:
        raise ResumeError(f"{SNAPSHOT}: provenance.versions.pgrc={version!r} is not a version number") from None


def status_of(run_dir: Path) -> str:
    """ok | interrupted | stopped | unfinished (no results.json yet)."""
    path = run_dir / RESULTS
    if not os.path.lexists(path):
        return "unfinished"
    try:
        body = runfiles.read_json(path)
    except (ValueError, UnicodeDecodeError, FileNotFoundError):
        return "unfinished"
    return str(body.get("status", "unfinished")) if isinstance(body, dict) else "unfinished"


def verify_finished(run_dir: Path) -> None:
    """A finished run, as it was written: its results.json's digest and its journal's chains
    (``pgrc.runs.journal.verify_run``), checked before a resume says it is finished."""
    from pgrc.runs.journal import verify_run

    runfiles.check_run_dir(run_dir)
    verify_run(run_dir)


def run_dirs(root: Path) -> list[Path]:
    """``root`` if it holds a run; else the runs of a multirun directory below it, in order."""
    if (root / SNAPSHOT).exists() or (root / ".hydra" / "config.yaml").exists():
        return [root]
    found = sorted({p.parent for pat in (f"*/{SNAPSHOT}", f"*/*/{SNAPSHOT}", "*/.hydra/config.yaml")
                    for p in root.glob(pat)} - {root})
    return [d if d.name != ".hydra" else d.parent for d in found]


# -- pgrc-resume -------------------------------------------------------------------------------
