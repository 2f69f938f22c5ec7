"""The files of a run directory, written as data: never through a link, never outside the directory.

A run directory can come from anyone (a colleague's run, a download, a directory someone else can
write to). pgrc therefore opens every file it writes there with ``O_NOFOLLOW`` and refuses one that
is not a plain file of its own (a symbolic link, a hard link shared with another file, a device),
and a tool that continues a run (``pgrc-resume``, ``pgrc-tell``) checks the whole directory before
it writes anything (``check_run_dir``). Files that are replaced (``results.json``, ``run.json``)
are written to a fresh temporary file and renamed over the old one; a rename replaces a link
itself, never its target.
"""

from __future__ import annotations

import errno
import io
import os
import stat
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
