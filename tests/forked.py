"""pgrc's console scripts run as processes forked from one that has imported them already.

A ``pgrc`` subprocess spends most of a refused command's second importing Python, Hydra, NumPy
and the plugins. ``Scripts`` starts one server process (this file run as a script) that imports
the console scripts' modules and the installed plugins once, then forks one child per command: the
child is a process of its own (its own working directory, environment, stdin on /dev/null, stdout
and stderr captured, ``sys.argv`` as the console script sets it, its exit code the process's, an
uncaught exception's traceback printed and exit code 1 by the interpreter, atexit handlers run),
it only does not import again. ``Scripts.run`` answers as ``subprocess.run(..., capture_output=True,
text=True, timeout=...)`` does.

What it cannot stand in for, the tests run as real console scripts: a command whose PYTHONPATH or
MUJOCO_GL differs from the server's (refused here), one that needs a module to be missing, and at
least one end-to-end run of each console script in the test files that use this.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

#: the settings read when a module is imported: a command must have the server's
IMPORT_TIME_ENV = ("PYTHONPATH", "MUJOCO_GL", "PYTHONHASHSEED", "PYTHONSAFEPATH")


def _console_scripts() -> dict[str, str]:
    from importlib.metadata import distribution

    return {ep.name: ep.value for ep in distribution("pgrc").entry_points if ep.group == "console_scripts"}


#: what a refused or composed command imports on its way, besides its console script's module:
#: Hydra's plugins, the installed pgrc plugins and pgrc's config, planning and optimizers (not
#: what a run imports: plots, MuJoCo rendering, Ray; a bigger server forks slower)
PRELOAD = ("hydra._internal.core_plugins.basic_launcher", "hydra._internal.core_plugins.basic_sweeper",
           "hydra._internal.core_plugins.bash_completion", "hydra._internal.core_plugins.fish_completion",
           "hydra._internal.core_plugins.zsh_completion", "hydra._internal.core_plugins.file_config_source",
           "hydra._internal.core_plugins.importlib_resources_config_source",
           "hydra._internal.core_plugins.structured_config_source",
           "hydra_plugins.hydra_joblib_launcher.joblib_launcher",
           "hydra_plugins.hydra_optuna_sweeper.optuna_sweeper", "multiprocessing.connection", "numpy.random", "difflib",
           "pgrc.config", "pgrc.plugins", "pgrc.presets", "pgrc.evaluation.evaluators", "pgrc.evaluation.manual",
           "pgrc.learning.planning", "pgrc.optimizers", "pgrc.runs.journal", "pgrc.runs.progress", "pgrc_conf")


def _preload() -> None:
    import importlib
    from importlib.metadata import entry_points

    for ep in entry_points(group="pgrc"):  # the installed plugins' modules
        importlib.import_module(ep.value.partition(":")[0])
    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:  # not installed here: the command finds it missing itself
            pass


def _serve() -> None:
    """The server's loop: one JSON request a line on stdin, replies on the stdout it started with."""
    import importlib

    replies = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # what an import prints goes to stderr, not into the replies
    requests = sys.stdin.buffer
    sys.path[0] = str(Path(sys.executable).parent)  # as for the console script: its directory first
    scripts = _console_scripts()
    for module in sorted({v.partition(":")[0] for v in scripts.values()}):
        importlib.import_module(module)
    _preload()
    # a child forked while another thread holds a lock would inherit the lock held
    assert threading.active_count() == 1, f"the imports started threads: {threading.enumerate()}"
    replies.write(json.dumps({"ready": os.getpid()}) + "\n")
    while True:
        line = requests.readline()
        if not line:
            return
        req = json.loads(line)
        sys.stdout.flush(), sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(req, scripts, replies)  # raises SystemExit: the process ends
        replies.write(json.dumps({"pid": pid}) + "\n")
        _, status, usage = os.wait4(pid, 0)
        replies.write(json.dumps({"code": os.waitstatus_to_exitcode(status),
                                  "cpu_s": usage.ru_utime + usage.ru_stime}) + "\n")


def _child(req: dict, scripts: dict[str, str], replies) -> None:
    import importlib

    replies.close()  # the server's; its requests' stdin is replaced by /dev/null below
    os.setpgid(0, 0)  # its own process group: a timeout kills it and what it started
    os.chdir(req["cwd"])
    os.environ.clear()
    os.environ.update(req["env"])
    for fd, (path, flags) in enumerate(((os.devnull, os.O_RDONLY), (req["out"], os.O_WRONLY | os.O_TRUNC),
                                        (req["err"], os.O_WRONLY | os.O_TRUNC))):
        new = os.open(path, flags)
        os.dup2(new, fd)
        os.close(new)
    module, _, func = scripts[req["script"]].partition(":")
    sys.argv = [str(Path(sys.executable).parent / req["script"]), *req["args"]]
    sys.exit(getattr(importlib.import_module(module), func)())  # the console script's own body


class Scripts:
    """One server (see the module's doc) in ``env`` (default: this process's environment), its
    PYTHONPATH starting with ``pythonpath``."""

    def __init__(self, pythonpath: list[str] = (), env: dict[str, str] | None = None) -> None:
        self.env = dict(os.environ if env is None else env)
        path = os.pathsep.join([*map(str, pythonpath), self.env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        if path:
            self.env["PYTHONPATH"] = path
        self.proc = subprocess.Popen([sys.executable, __file__], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     env=self.env, text=True, bufsize=1)
        self.tmp = tempfile.TemporaryDirectory(prefix="pgrc-forked-")
        ready = self._reply(300)
        assert "ready" in ready, ready
        self.count, self.cpu_s = 0, 0.0  # commands run, their CPU seconds

    def _reply(self, timeout: float) -> dict:
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        if not ready:
            raise TimeoutError
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the console-script server died (exit {self.proc.wait()})")
        return json.loads(line)

    def serves(self, env: dict[str, str]) -> bool:
        """Whether a command in ``env`` runs here as it would as a console script."""
        return all(env.get(key) == self.env.get(key) for key in IMPORT_TIME_ENV)

    def run(self, script: str, args: list[str], cwd: Path | str | None = None, env: dict[str, str] | None = None,
            timeout: float = 120) -> subprocess.CompletedProcess:
        env = dict(os.environ if env is None else env)
        if not self.serves(env):
            raise ValueError(f"{[(k, env.get(k)) for k in IMPORT_TIME_ENV]} differ from the server's "
                             f"{[(k, self.env.get(k)) for k in IMPORT_TIME_ENV]}: run the console script")
        self.count += 1
        out, err = (Path(self.tmp.name) / f"{self.count}.{n}" for n in ("out", "err"))
        out.write_bytes(b"")
        err.write_bytes(b"")
        req = {"script": script, "args": [str(a) for a in args], "cwd": str(cwd or os.getcwd()), "env": env,
               "out": str(out), "err": str(err)}
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        pid = self._reply(60)["pid"]
        try:
            reply = self._reply(timeout)
        except TimeoutError:
            os.killpg(pid, signal.SIGKILL)
            self._reply(60)
            raise subprocess.TimeoutExpired([script, *args], timeout, out.read_text(), err.read_text()) from None
        self.cpu_s += reply["cpu_s"]
        return subprocess.CompletedProcess([script, *args], reply["code"], out.read_text(), err.read_text())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)
        self.tmp.cleanup()


if __name__ == "__main__":
    _serve()
