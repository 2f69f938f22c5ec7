"""The files of a run directory, written as data: never through a link, never outside the directory.

A run directory can come from anyone (a colleague's run, a download, a directory someone else can
write to). pgrc therefore opens every file it writes there with ``O_NOFOLLOW`` and refuses one that
is not a plain file of its own (a symbolic link, a hard link shared with another file, a device),
and a tool that continues a run (``pgrc-resume``, ``pgrc-tell``) checks the whole directory before
it writes anything (``check_run_dir``). Files that are replaced (``results.json``, ``run.json``)
are written to a fresh temporary file and renamed over the old one; a rename replaces a link
itself, never its target.

Files are read the same careful way (``read_bytes``, ``read_json``, ``open_lines``): only a regular
file is read (a FIFO, a device such as ``/dev/zero`` or a directory is refused at once, never
waited on), up to a size limit, and JSON nested too deep to parse is one line, not a traceback.

One process at a time owns a run directory (``claim``): a run claims its directory when it creates
it (``mkdir``, then the lock file ``run.lock`` created exclusively) and holds an ``flock`` on the
lock file for its life; ``pgrc-resume`` takes the same lock before it reads the journal. The lock
is the kernel's: a process killed with SIGKILL releases it; the file's content (the holder's pid,
command, start) is only information.
"""

from __future__ import annotations

import errno
import fcntl
import io
import json
import os
import socket
import stat
import sys
import time
from pathlib import Path
from typing import IO

from pgrc.errors import PgrcError


class RunDirError(PgrcError):
    """A file of a run directory that pgrc will not write: a link, a shared hard link, not a file."""


def _refuse(path: Path, what: str) -> RunDirError:
    return RunDirError(f"{path}: {what}; pgrc writes only plain files of the run directory itself "
                       f"(a run directory is data: remove the link, or use a fresh run directory)")


def _check_fd(fd: int, path: Path) -> None:
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise _refuse(path, "is not a regular file")
    if st.st_nlink > 1:
        os.close(fd)
        raise _refuse(path, f"is a hard link shared with {st.st_nlink - 1} other name(s)")


def open_fd(path: str | Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` that follows no link and accepts only a plain file with a single name."""
    path = Path(path)
    try:
        fd = os.open(path, flags | os.O_NOFOLLOW | os.O_CLOEXEC, mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _refuse(path, "is a symbolic link") from None
        raise
    _check_fd(fd, path)
    return fd


def open_text(path: str | Path, mode: str) -> IO[str]:
    """A text file of the run directory opened for writing (``"w"``) or appending (``"a"``)."""
    flags = {"w": os.O_WRONLY | os.O_CREAT | os.O_TRUNC, "a": os.O_WRONLY | os.O_CREAT | os.O_APPEND}[mode]
    return io.open(open_fd(path, flags), mode, encoding="utf-8", closefd=True)


def open_binary(path: str | Path) -> IO[bytes]:
    """A binary file of the run directory, created or truncated (a plot, a recording)."""
    return io.open(open_fd(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), "wb", closefd=True)


def truncate(path: str | Path, size: int) -> None:
    """Cut a file of the run directory to ``size`` bytes (a torn last journal line)."""
    fd = open_fd(path, os.O_RDWR)
    try:
        os.ftruncate(fd, size)
    finally:
        os.close(fd)


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Replace ``path`` with ``data``: written to ``NAME.tmp`` (created afresh), then renamed."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    if os.path.lexists(tmp):
        os.unlink(tmp)  # unlinking a link removes the link, not what it points to
    fd = open_fd(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        with io.open(fd, "wb", closefd=True) as f:
            f.write(raw)
    except BaseException:
        os.unlink(tmp)  # a full disk leaves no half file behind
        raise
    os.replace(tmp, path)


def write_file(path: str | Path, data: str | bytes) -> None:
    """A tool's output file (a plot, a report), outside a run's own files: refused when it is a
    link now (``refuse_link``: the user named a file that leads elsewhere), else ``write_atomic``."""
    refuse_link(path)
    write_atomic(path, data)


def refuse_link(path: str | Path) -> None:
    """For a file a library opens by name (Rerun's recording): refuse one that is a link now."""
    path = Path(path)
    if path.is_symlink():
        raise _refuse(path, "is a symbolic link")
    if path.is_file() and path.stat().st_nlink > 1:
        raise _refuse(path, f"is a hard link shared with {path.stat().st_nlink - 1} other name(s)")


def check_run_dir(run_dir: str | Path) -> None:
    """Refuse a run directory that holds a link (symbolic, or a hard link to a file elsewhere), in
    itself or in ``.hydra/``: a tool that continues a run writes nothing until this passes."""
    run_dir = Path(run_dir)  # itself possibly a link: the directory the user named
    for folder in (run_dir, run_dir / ".hydra"):
        if folder is not run_dir and folder.is_symlink():
            raise _refuse(folder, "is a symbolic link")
        if not folder.is_dir():
            continue
        for entry in sorted(os.scandir(folder), key=lambda e: e.name):
            p = Path(entry.path)
            if entry.is_symlink():
                raise _refuse(p, "is a symbolic link")
            st = entry.stat(follow_symlinks=False)
            if stat.S_ISREG(st.st_mode) and st.st_nlink > 1:
                raise _refuse(p, f"is a hard link shared with {st.st_nlink - 1} other name(s)")


# -- reading: regular files only, bounded ----------------------------------------------------------

#: the most a JSON file of a run (results.json, run.json, pending.json) may hold, in bytes
JSON_LIMIT = 256 * 2**20


def _open_regular(path: Path) -> int:
    """A read-only descriptor of ``path`` if it is a regular file: opened without blocking (a FIFO
    would wait for a writer), then checked (a FIFO, a device, a directory is refused)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a directory" if stat.S_ISDIR(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a socket"
                if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise RunDirError(f"{path}: is {kind}, not a regular file; pgrc reads only plain files of a run directory")
    return fd


def read_bytes(path: str | Path, limit: int | None = JSON_LIMIT) -> bytes:
    """The content of the regular file ``path``, at most ``limit`` bytes (``RunDirError`` beyond);
    ``FileNotFoundError`` when there is none."""
    path = Path(path)
    fd = _open_regular(path)
    with io.open(fd, "rb", closefd=True) as f:
        data = f.read() if limit is None else f.read(limit + 1)
    if limit is not None and len(data) > limit:
        raise RunDirError(f"{path}: larger than {limit // 2**20} MiB; not a file a pgrc run writes")
    return data


def read_text(path: str | Path, limit: int | None = JSON_LIMIT) -> str:
    """``read_bytes`` decoded as UTF-8 (``UnicodeDecodeError`` when it is not)."""
    return read_bytes(path, limit).decode("utf-8")


def read_json(path: str | Path, limit: int | None = JSON_LIMIT) -> object:
    """The JSON value in the regular file ``path`` (``read_bytes``). Invalid JSON raises
    ``ValueError`` as ``json.loads`` does (callers say what the file should be); JSON nested too
    deep to parse is a ``RunDirError``."""
    text = read_text(path, limit)
    return loads(text, path)


def loads(text: str | bytes, path: str | Path) -> object:
    """``json.loads`` with a nesting too deep to parse refused in one line (``RunDirError``)."""
    try:
        return json.loads(text)
    except RecursionError:
        raise RunDirError(f"{path}: JSON nested too deep to read; not a file a pgrc run writes") from None


def open_lines(path: str | Path) -> IO[bytes]:
    """The regular file ``path`` opened for reading in binary (a journal, read line by line)."""
    return io.open(_open_regular(Path(path)), "rb", closefd=True)


# -- one process per run directory -----------------------------------------------------------------

#: the lock file of a run directory: flock'ed by the process that owns the directory
LOCK = "run.lock"
#: what a directory may hold when a run claims it: what Hydra writes into a job's directory first
HYDRA_ENTRIES = (".hydra",)

_HELD: dict[str, int] = {}  # the run directories this process owns: real path -> the lock file's descriptor


class RunDirBusy(RunDirError):
    """A run directory another process owns (its lock is held)."""


def _key(run_dir: Path) -> str:
    return os.path.realpath(run_dir)


def _holder(path: Path, wait_s: float = 2.0) -> str:
    """Who holds the lock file ``path``, from what it says (it is written right after the lock is
    taken: wait a little for it)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            info = json.loads(read_bytes(path, 64 * 1024) or b"null")
        except (OSError, ValueError, RunDirError):
            info = None
        if isinstance(info, dict) or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if not isinstance(info, dict):
        return "another process"
    what = f"pid {info.get('pid')}"
    if info.get("host") and info.get("host") != socket.gethostname():
        what += f" on {info['host']}"
    if info.get("command"):
        what += f" ({info['command']})"
    return what


def _take(fd: int, path: Path, run_dir: Path, hint: str, wait_s: float = 1.0) -> None:
    """flock ``fd`` and write who holds it; ``RunDirBusy`` when another process holds it still
    after ``wait_s`` (a process that only looks who holds it, ``_claimed``, holds it for an instant)."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            if time.monotonic() < deadline:
                time.sleep(0.02)
                continue
            os.close(fd)
            raise _busy(run_dir, hint) from None
    info = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(
        [os.path.basename(sys.argv[0] or "python"), *sys.argv[1:]])[:500], "since": time.time()}
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
    _HELD[_key(run_dir)] = fd


def _busy(run_dir: Path, hint: str) -> RunDirBusy:
    return RunDirBusy(f"run directory {run_dir} is in use by {_holder(run_dir / LOCK)}: one process at a time owns "
                      f"a run directory; {hint}")


def owns(run_dir: str | Path) -> bool:
    """This process holds ``run_dir``'s lock."""
    return _key(Path(run_dir)) in _HELD


def claim_fresh(run_dir: str | Path) -> bool:
    """Make ``run_dir`` this process's run directory for a new run: created here (``mkdir``), or an
    existing directory that holds nothing but what Hydra writes first (``.hydra/``, its log), and
    its lock file created exclusively and locked. Of two processes that claim one directory at the
    same time exactly one succeeds; the other gets ``RunDirError`` (one line naming the directory
    and, when it still runs, the holder). Returns False when this process owns it already."""
    from pgrc.runs.resume import holds_run, refusal

    run_dir = Path(run_dir)
    if os.path.islink(run_dir):
        raise _refuse_dir(run_dir, "is a symbolic link" + ("" if run_dir.exists() else " to nothing"))
    if owns(run_dir):
        return False
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.mkdir(run_dir)
    except FileExistsError:
        if not run_dir.is_dir() or os.path.islink(run_dir):
            raise _refuse_dir(run_dir, "is not a directory") from None
    lock = run_dir / LOCK
    others = sorted(e for e in os.listdir(run_dir) if e != LOCK and e not in HYDRA_ENTRIES and not e.endswith(".log"))
    if others:  # nothing of the user's is overwritten: refused before anything is written
        if holds_run(run_dir):
            raise RunDirError(refusal(run_dir))
        raise _refuse_dir(run_dir, f"holds files of its own ({', '.join(others[:3])}{', ...' if len(others) > 3 else ''})")
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except FileExistsError:
        raise _claimed(run_dir) from None
    _take(fd, lock, run_dir, "give another directory (hydra.run.dir=...)", wait_s=5.0)
    return True


def _refuse_dir(run_dir: Path, what: str) -> RunDirError:
    return RunDirError(f"run directory {run_dir} {what}; a run writes only into a fresh directory it creates: give "
                       f"one that does not exist yet (hydra.run.dir=...)")


def _claimed(run_dir: Path) -> RunDirError:
    """A directory whose lock file exists: a run owns it now, or owned it."""
    from pgrc.runs.resume import holds_run, refusal

    lock = run_dir / LOCK
    deadline = time.monotonic() + 2.0  # a claim just made: its holder locks it and says who it is at once
    while True:
        try:
            fd = _open_regular(lock)
        except (OSError, RunDirError):
            return RunDirError(refusal(run_dir))
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            said = os.fstat(fd).st_size > 0
        except BlockingIOError:
            return _busy(run_dir, "give another directory (hydra.run.dir=...)")
        finally:
            os.close(fd)
        if said or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if holds_run(run_dir):
        return RunDirError(refusal(run_dir))
    return _refuse_dir(run_dir, f"was claimed by a run that ended before it wrote anything ({_holder(lock, 0)})")


def refuse_busy(run_dir: str | Path, hint: str) -> None:
    """``RunDirBusy`` when another process owns ``run_dir`` now (its lock is held); writes nothing."""
    run_dir = Path(run_dir)
    lock = run_dir / LOCK
    if owns(run_dir) or not os.path.lexists(lock):
        return
    try:
        fd = _open_regular(lock)
    except (OSError, RunDirError):
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _busy(run_dir, hint) from None
    finally:
        os.close(fd)


def claim_existing(run_dir: str | Path) -> bool:
    """Own the run directory ``run_dir`` (a resume, an answer): its lock file (created if an older
    pgrc wrote the run) locked, or ``RunDirBusy`` naming the process that holds it. Returns False
    when this process owns it already."""
    from pgrc.runs.resume import holds_run

    run_dir = Path(run_dir)
    if owns(run_dir):
        return False
    lock = run_dir / LOCK
    if not os.path.lexists(lock) and not holds_run(run_dir):
        return False  # no run here: nothing to own (the caller refuses it)
    fd = open_fd(lock, os.O_RDWR | os.O_CREAT)
    _take(fd, lock, run_dir, "wait for it to end (a stopped run goes on with 'pgrc-resume "
                             f"{run_dir}')")
    return True


def release(run_dir: str | Path, unlink: bool = False) -> None:
    """Give up ``run_dir`` (the lock; ``unlink``: its file too, for a claim taken back)."""
    fd = _HELD.pop(_key(Path(run_dir)), None)
    if fd is None:
        return
    if unlink:
        try:
            os.unlink(Path(run_dir) / LOCK)
        except FileNotFoundError:
            pass
    os.close(fd)
