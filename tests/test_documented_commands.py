"""Every command line documented in README.md and docs/*.md runs as written (slow tier).

Each ```bash block's lines run in order, with bash, in one temporary directory per document (so
``mkdir myconf`` then ``pgrc strategies=mine ...`` work as a reader would type them), with the
installed console scripts first on ``PATH``. ``outputs/DATE/TIME`` and ``multirun/DATE/TIME``
stand for the newest such directory the document's earlier commands made.

A command too long for CI runs as the cheap variant given in ``CHEAP`` below, one that keeps its
config valid; and every ``pgrc`` command line of the docs — in a block or inline in the text —
also composes with ``--cfg job`` (Hydra prints the config and exits 0, nothing written: each a
process forked from one that imported pgrc once, in the document's environment, tests/forked.py). Commands
known to fail are in ``KNOWN_BROKEN`` with the reason: they are strict xfails, so fixing one
shows up as a failure until its entry goes.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "docs" / "reports").glob("*.md"))]
TIMEOUT_S = 900  # per command: a loaded 2-core machine is many times slower than an idle one
AS_WRITTEN_TIMEOUT_S = 300  # a command without a CHEAP entry that takes longer needs one

# {ROOT}: the checkout; {SITE}: a directory on the document's PYTHONPATH (a throwaway install target).
TINY = "budget.factor=1.2 final.repeats=1"  # the soccer demo in seconds: the smallest budget that learns every layer
#: documented command (as written, without its comment) -> (what CI runs instead, why).
CHEAP: dict[str, tuple[str, str]] = {
    # README.md
    "pip install -e . && pgrc": ("pgrc --cfg job", "the test runs inside that install (.ci/run makes it); "
                                                   "the demo runs below (`pgrc`)"),
    'pip install -e ".[test]" && python -m pytest': (
        "python -m pytest -q --collect-only -p no:cacheprovider {ROOT}", "the test is part of that suite: collect it only"),
    "pgrc": (f"pgrc {TINY} repeats=1", "the demo takes minutes on 2 cores"),
    # runs other than the demo's write beside outputs/, so that outputs/DATE/TIME below is the demo's
    "pgrc experiment=paper": (f"pgrc experiment=paper {TINY} repeats=1 rerun=off evaluator=process evaluator.workers=2 "
                              "hydra.run.dir=paper-run", "the paper's protocol takes minutes; on the demo's two "
                              "workers (no result depends on the evaluator)"),
    "pgrc scenario=synthetic rerun=off": ("pgrc scenario=synthetic rerun=off hydra.run.dir=synthetic-run",
                                          "runs as written, beside outputs/"),
    "pgrc experiment=paper common_random_numbers=true evaluator=process evaluator.workers=2 rerun=off": (
        "pgrc experiment=paper common_random_numbers=true evaluator=process evaluator.workers=2 rerun=off --cfg job",
        "the paper's protocol takes minutes (experiments/bench_protocol.py times it)"),
    "pgrc experiment=learn evaluator=process evaluator.workers=2": (
        "pgrc experiment=learn evaluator=process evaluator.workers=2 --cfg job",
        "a minute or more on a shared machine: experiments/learn_protocol.py runs it"),
    "pgrc experiment=paper algorithm=pgrc_paper": (
        "pgrc experiment=paper algorithm=pgrc_paper --cfg job", "as experiment=paper, with another algorithm option"),
    "pgrc experiment=paper algorithm=pg": (
        "pgrc experiment=paper algorithm=pg --cfg job", "as experiment=paper, with another algorithm option"),
    "pgrc experiment=paper algorithm=cmaes algorithm.sigma0=0.1": (
        "pgrc experiment=paper algorithm=cmaes algorithm.sigma0=0.1 --cfg job",
        "as experiment=paper, with another algorithm option (tests/test_contracts.py runs cmaes)"),
    "pgrc experiment=paper algorithm=nevergrad algorithm.optimizer=TBPSA": (
        "pgrc experiment=paper algorithm=nevergrad algorithm.optimizer=TBPSA --cfg job",
        "as experiment=paper, with another algorithm option: docs/writing-optimizers.md's "
        "`pgrc algorithm=nevergrad algorithm.optimizer=TBPSA scenario=synthetic rerun=off` runs it as written"),
    "pgrc experiment=paper algorithm=optuna algorithm.sampler=tpe": (
        "pgrc algorithm=optuna algorithm.sampler=tpe scenario=synthetic rerun=off budget.factor=2 hydra.run.dir=optuna-run",
        "the optimizer on the synthetic world, beside outputs/ (tests/test_library_optimizers.py runs it on more)"),
    "pgrc evaluator=process evaluator.workers=2": (
        "pgrc evaluator=process evaluator.workers=2 --cfg job", "the demo's own evaluator: `pgrc` above ran it"),
    "pgrc -m algorithm=pg,pgrc seed=0,1,2,3,4": (
        "pgrc -m algorithm=pg,pgrc seed=0,1 scenario=synthetic rerun=off budget.factor=2 final.repeats=1",
        "ten soccer demos: four small synthetic runs"),
    "pgrc -m hydra/launcher=joblib algorithm=pg,pgrc seed=0,1,2": (
        "pgrc -m hydra/launcher=joblib algorithm=pg,pgrc seed=0,1 scenario=synthetic rerun=off budget.factor=2 "
        "final.repeats=1", "six soccer demos: four small synthetic runs"),
    "pgrc experiment=robot evaluator=manual": (
        "pgrc experiment=robot evaluator=manual --cfg job", "asks a person for every score (tests/test_manual.py drives it)"),
    "pgrc-field outputs/DATE/TIME": (
        "pgrc-field --help", "serves a page until stopped, for a manual run (tests/test_field_page.py serves and drives it)"),
    'python -m pytest -m "not slow"': (
        'python -m pytest -q --collect-only -m "not slow" -p no:cacheprovider {ROOT}',
        "the test is part of that suite: collect the fast tier only"),
    # docs/resume.md
    "PGRC_PROGRESS_EVERY=10 pgrc scenario=attack_left evaluator=process evaluator.workers=2 rerun=off budget.factor=2 final.repeats=2": (
        "PGRC_PROGRESS_EVERY=10 pgrc scenario=attack_left evaluator=process evaluator.workers=2 rerun=off budget.factor=2 "
        "final.repeats=2 --cfg job", "a soccer run of minutes; tests/test_resume.py checks the progress lines"),
    "rerun outputs/DATE/TIME/pgrc.rrd": (
        "rerun rrd verify outputs/DATE/TIME/pgrc.rrd", "opens a viewer window: check the file loads instead"),
    # docs/writing-plugins.md
    # docs/writing-optimizers.md
    'pip install -e ".[nevergrad,optuna]"': (
        'python -c "import nevergrad, optuna"', "the test extra installs both (.ci/run makes that install)"),
    "pip install -e examples/pgrc-soccer-kick": (
        "python -m pip install -q --no-deps --target {SITE} {ROOT}/examples/pgrc-soccer-kick",
        "install into a throwaway target on this document's PYTHONPATH, not into the test's environment"),
    "pgrc strategies=dive": ("pgrc strategies=dive --cfg job", "the plugin's strategy learned on the soccer world "
                             "(~50 s): tests/test_example_soccer_plugin.py learns it, at a tiny budget"),
    "pgrc 'strategies=[paper,dive]'": (
        "pgrc 'strategies=[paper,dive]' --cfg job", "the demo with a sixth strategy: `pgrc strategies=dive` ran dive"),
    "pgrc '~strategies' '+strategies.S6=[aligning_approach,gradual_reach,head_dive_kick]'": (
        "pgrc '~strategies' '+strategies.S6=[aligning_approach,gradual_reach,head_dive_kick]' --cfg job",
        "a soccer run: tests/test_example_soccer_plugin.py learns this chain, at a tiny budget"),
    "pgrc-plugins --plugin mymod": (
        "touch mymod.py && PYTHONPATH=.:$PYTHONPATH pgrc-plugins --plugin mymod",
        "mymod stands for the reader's module: an empty one on PYTHONPATH"),
}
#: documented command -> why it fails today (a strict xfail: remove the entry once it works).
KNOWN_BROKEN: dict[str, str] = {
    "pgrc algorithm=one_plus_lambda algorithm.lam=6 scenario=synthetic rerun=off":
        "needs the guide's my-es package installed (the reader writes it; no examples/ package ships it)",
    "pgrc scenario=penalty scenario.options.distance=2":  # inline in docs/writing-plugins.md
        "needs the guide's Penalty scenario installed as a plugin (the reader writes its module; none ships it)",
}


#: documents whose commands are not run yet, and why (their variants are still to be written).
NOT_RUN_YET: dict[str, str] = {
    # every line of it needs what CI cannot have: several machines (`ray start --head`, `ray start
    # --address=HEAD_IP`, `ray://HEAD_IP`), installs into the test environment (`pip install -e
    # ".[ray-launcher]"` downgrades cloudpickle for every other test), launchers outside the test
    # extra (submitit, Hydra's Ray launcher), or the paper's protocol on Ray (minutes). What they
    # exercise runs in tests/test_evaluators.py instead: evaluator=ray on a local instance (identical
    # journals, a killed actor retried), joblib x process, and a 3-trial Optuna sweep.
    "docs/cluster.md": "multi-machine and install commands; covered by tests/test_evaluators.py (see above)",
}


# -- reading the docs ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Documented:
    doc: Path
    line: int
    command: str  # as written, without its trailing comment

    @property
    def where(self) -> str:
        return f"{self.doc.relative_to(ROOT)}:{self.line}"

    @property
    def key(self) -> str:
        return f"{self.command}@{self.doc.relative_to(ROOT)}"


def strip_comment(line: str) -> str:
    """``line`` without a shell comment (a ``#`` starting a word, outside quotes)."""
    quote = None
    for i, c in enumerate(line):
        if quote:
            quote = None if c == quote else quote
        elif c in "'\"":
            quote = c
        elif c == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i].rstrip()
    return line.rstrip()


def bash_blocks(doc: Path) -> list[Documented]:
    """The command lines of ``doc``'s ```bash blocks, in order (``\\`` continuations joined)."""
    found, block, start, pending = [], False, 0, ""
    for n, raw in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
        if raw.strip().startswith("```"):
            block = raw.strip() in ("```bash", "```sh", "```shell", "```console") if not block else False
            continue
        if not block:
            continue
        line = strip_comment(raw)
        if pending:
            line = pending + " " + line.strip()
        else:
            start = n
        if line.endswith("\\"):
            pending = line[:-1].rstrip()
            continue
        pending = ""
        if line.strip():
            found.append(Documented(doc, start, line.strip()))
    return found


def inline_pgrc_commands(doc: Path) -> list[Documented]:
    """``pgrc ...`` command lines quoted inline in the text (`` `pgrc experiment=paper` ``, also
    when the span wraps onto the next line)."""
    lines, block = [], False
    for raw in doc.read_text(encoding="utf-8").splitlines():
        fence = raw.strip().startswith("```")
        block = not block if fence else block
        lines.append("" if block or fence else raw)  # code blocks are the other test's
    text = "\n".join(lines)
    found = []
    for m in re.finditer(r"`([^`]+)`", text):
        span = " ".join(m.group(1).split())
        words = span.split()
        program = next((w for w in words if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", w)), "")
        if program == "pgrc" and "..." not in span and "<" not in span:
            found.append(Documented(doc, text[: m.start()].count("\n") + 1, span))
    return found


def documented() -> list[Documented]:
    return [c for doc in DOCS for c in bash_blocks(doc)]


def simple_commands(line: str) -> list[list[str]]:
    """The simple commands of a shell line (split at ``;``, ``&&``, ``||``, ``|``), as words."""
    lexer = shlex.shlex(line, posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    commands, current = [], []
    for token in lexer:
        if token in (";", "&&", "||", "|", "&"):
            commands.append(current)
            current = []
        else:
            current.append(token)
    return [c for c in commands + [current] if c]


def pgrc_compositions(words: list[str]) -> list[tuple[dict[str, str], list[str]]]:
    """For a ``pgrc`` simple command: (environment, argv) of its ``--cfg job`` variants — one per
    value of each swept key of a multirun (Hydra refuses ``--cfg`` with ``-m``); none for ``--help``."""
    env, i = {}, 0
    while i < len(words) and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[i]):
        key, _, value = words[i].partition("=")
        env[key] = value
        i += 1
    if i >= len(words) or words[i] != "pgrc":
        return []
    args = [a for a in words[i + 1:] if a not in ("-m", "--multirun")]
    if any(a in ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i") for a in args):
        return []
    swept = {j: a.split("=", 1)[1].split(",") for j, a in enumerate(args)
             if "=" in a and "," in a.split("=", 1)[1] and not a.split("=", 1)[1].startswith(("[", "{", "'", '"'))}
    first = [a if j not in swept else f"{a.split('=', 1)[0]}={swept[j][0]}" for j, a in enumerate(args)]
    variants = [first]
    for j, values in swept.items():
        for v in values[1:]:
            variants.append([*first[:j], f"{args[j].split('=', 1)[0]}={v}", *first[j + 1:]])
    return [(env, ["pgrc", *v, "--cfg", "job"]) for v in variants]


# -- running them ------------------------------------------------------------------------------------


class Session:
    """One document's working directory and environment, shared by its commands in order."""

    def __init__(self, base: Path) -> None:
        self.cwd = base / "work"
        self.site = base / "site"
        self.cwd.mkdir(parents=True)
        self.site.mkdir()
        path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
        self.env = dict(os.environ, PATH=path, PYTHONPATH=str(self.site), COLUMNS="200",
                        XDG_CONFIG_HOME=str(base / "xdg_config"), XDG_DATA_HOME=str(base / "xdg_data"),
                        MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        self.env.pop("HYDRA_FULL_ERROR", None)
        self._scripts = None

    @property
    def scripts(self):
        """The console scripts forked in this document's environment (started when first asked for)."""
        from forked import Scripts

        if self._scripts is None:
            self._scripts = Scripts(env=self.env)
        return self._scripts

    def close(self) -> None:
        if self._scripts is not None:
            self._scripts.close()

    def newest(self, top: str) -> str | None:
        runs = sorted((p for p in (self.cwd / top).glob("*/*") if p.is_dir()), key=lambda p: p.stat().st_mtime)
        return str(runs[-1].relative_to(self.cwd)) if runs else None

    def expand(self, line: str) -> str:
        for top in ("outputs", "multirun"):
            newest = self.newest(top)
            if newest is not None:
                line = line.replace(f"{top}/DATE/TIME", newest)
        return line.replace("{ROOT}", shlex.quote(str(ROOT))).replace("{SITE}", shlex.quote(str(self.site)))

    def bash(self, line: str, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess:
        return subprocess.run(["bash", "-c", f"set -euo pipefail\n{line}"], cwd=self.cwd, env=self.env,
                              capture_output=True, text=True, timeout=timeout)

    def compose(self, extra_env: dict[str, str], argv: list[str]) -> subprocess.CompletedProcess:
        env = dict(self.env, **{k: self.expand(v) for k, v in extra_env.items()})
        if argv[0] == "pgrc" and self.scripts.serves(env):
            return self.scripts.run("pgrc", argv[1:], cwd=self.cwd, env=env, timeout=TIMEOUT_S)
        return subprocess.run(argv, cwd=self.cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> dict[Path, Session]:
    made = {doc: Session(tmp_path_factory.mktemp(doc.stem)) for doc in DOCS}
    yield made
    for session in made.values():
        session.close()


def _failure(what: str, done: subprocess.CompletedProcess) -> str:
    return f"{what} exited {done.returncode}\nstdout: {done.stdout[-1500:]}\nstderr: {done.stderr[-2500:]}"


def check_compositions(session: Session, line: str, where: str) -> None:
    for words in simple_commands(session.expand(line)):
        for env, argv in pgrc_compositions(words):
            before = sorted(os.listdir(session.cwd))
            done = session.compose(env, argv)
            assert done.returncode == 0, _failure(f"{where}: {' '.join(argv)}", done)
            assert "algorithm:" in done.stdout, done.stdout[-1500:]
            assert sorted(os.listdir(session.cwd)) == before, f"{' '.join(argv)} wrote into {session.cwd}"


COMMANDS = documented()


@pytest.mark.parametrize("cmd", COMMANDS, ids=[c.where for c in COMMANDS])
def test_documented_command_runs(cmd: Documented, sessions, request):
    if str(cmd.doc.relative_to(ROOT)) in NOT_RUN_YET:
        pytest.skip(NOT_RUN_YET[str(cmd.doc.relative_to(ROOT))])
    session = sessions[cmd.doc]
    broken = KNOWN_BROKEN.get(cmd.command) or KNOWN_BROKEN.get(cmd.key)
    if broken:
        request.applymarker(pytest.mark.xfail(reason=broken, strict=True))
    check_compositions(session, cmd.command, cmd.where)
    line = CHEAP[cmd.command][0] if cmd.command in CHEAP else cmd.command
    try:
        done = session.bash(session.expand(line), TIMEOUT_S if cmd.command in CHEAP else AS_WRITTEN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{cmd.where}: {line} ran over {AS_WRITTEN_TIMEOUT_S} s: give it a cheap variant in CHEAP")
    assert done.returncode == 0, _failure(f"{cmd.where}: {line}", done)


INLINE = [c for doc in DOCS for c in inline_pgrc_commands(doc)]


@pytest.mark.parametrize("cmd", INLINE, ids=[c.where for c in INLINE])
def test_inline_pgrc_command_composes(cmd: Documented, sessions, request):
    """In the document's session, after its blocks ran (so the plugins they install are there)."""
    if str(cmd.doc.relative_to(ROOT)) in NOT_RUN_YET:
        pytest.skip(NOT_RUN_YET[str(cmd.doc.relative_to(ROOT))])
    broken = KNOWN_BROKEN.get(cmd.command) or KNOWN_BROKEN.get(cmd.key)
    if broken:
        request.applymarker(pytest.mark.xfail(reason=broken, strict=True))
    session = sessions[cmd.doc]
    (session.cwd / "mymod.py").write_text("")  # `mymod` in the docs stands for the reader's module
    check_compositions(session, cmd.command, cmd.where)


def test_the_tables_name_documented_commands_only():
    """An entry for a command the docs no longer show is stale: remove it."""
    shown = {c.command for c in COMMANDS + INLINE} | {c.key for c in COMMANDS + INLINE}
    stale = [k for k in [*CHEAP, *KNOWN_BROKEN] if k not in shown]
    assert not stale, f"CHEAP/KNOWN_BROKEN entries no longer documented: {stale}"
    assert COMMANDS, "no ```bash block found in README.md or docs/*.md"
