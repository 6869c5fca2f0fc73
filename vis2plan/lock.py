"""One writer at a time: the lock a command holds on the run directory or file it writes.

Two ``vis2plan symbolize --out R`` started together would each replace R's symbols, and the first's
result would be lost without a word; two ``track --out X.h5`` would delete each other's parts. A
command that writes a run (``symbolize``, ``train``, ``demo``) or an output file (``play``,
``import``, ``track``) therefore holds an exclusive ``flock`` on a hidden file beside its target,
``.<name>.lock``, for as long as it runs; a second one is refused at once, in one line naming the
holder's pid and command. The kernel drops the lock when its holder exits, however it exits (a
SIGKILL leaves no stale lock), and the holder removes the file when it is done.
"""

from __future__ import annotations

import fcntl
import os
from contextlib import ExitStack, contextmanager
from pathlib import Path

from vis2plan.rundir import RunError


class InUseError(RunError):
    """The target is being written by another command."""


def lock_path(target: str | os.PathLike) -> Path:
    """The lock file of ``target``: ``.<name>.lock`` in the same folder (never inside a run, whose
    files the toolkit checks, and there before the run folder is)."""
    target = Path(os.path.abspath(target))
    return target.parent / f".{target.name}.lock"


def _holder(fd: int) -> str:
    try:
        text = os.pread(fd, 200, 0).decode(errors="replace").split()
    except OSError:
        text = []
    return f"pid {text[0]} (vis2plan {' '.join(text[1:])})" if text else "another command"


@contextmanager
def hold(target: str | os.PathLike, command: str):
    """Hold the write lock of ``target`` (a run directory or an output file) while the block runs;
    :class:`InUseError` at once if another process holds it. Where no lock file can be made (the
    folder is missing or read-only) the block runs unlocked: the command's own checks then say
    what is wrong in its own words."""
    path = lock_path(target)
    fd = None
    while fd is None:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:
            yield
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = _holder(fd)
            os.close(fd)
            raise InUseError(f"{target} is in use by {who}; try again when it has finished") from None
        # the last holder may have removed the file between our open and our lock: lock the file
        # that is there now, or two commands would each hold a lock of their own
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            fd = None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {command}\n".encode(), 0)
        yield
    finally:
        try:
            os.unlink(path)  # still ours: we hold the lock on the file the path names
        except OSError:
            pass
        os.close(fd)


@contextmanager
def hold_all(targets: list, command: str):
    """Hold the locks of every target in ``targets`` (None entries skipped), in a fixed order."""
    with ExitStack() as stack:
        for t in sorted({os.path.abspath(t) for t in targets if t}):
            stack.enter_context(hold(t, command))
        yield
