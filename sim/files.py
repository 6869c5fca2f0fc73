"""Files written whole or not at all: a temporary file beside the target, renamed over it when
complete and removed if writing fails (a full disk, an interrupt).  Light (the standard library
only): the run directory's small files and the play data's large ones both write through it."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from glob import escape as glob_escape
from pathlib import Path


def umask_mode() -> int:
    """The mode a plain ``open`` would give a new file (``mkstemp`` makes 0600; artifacts are shared)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def temp_beside(path: Path, suffix: str = "") -> Path:
    """A new empty file ``.NAME.<pid>.<random>.tmp<suffix>`` beside ``path``, unique even between
    threads; :func:`clean_stale_temps` knows it by the pid (when ``suffix`` is empty)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp" + suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


@contextmanager
def replacing(path: Path, tmp_name: str | None = None, suffix: str | None = None):
    """Write ``path`` by way of a temporary file beside it: the block writes the path it is given,
    which then replaces ``path`` in one rename; if the block fails the temporary file is removed and
    ``path`` is as it was. ``tmp_name``: the temporary file's name (default a new
    :func:`temp_beside` ending in ``suffix``, by default ``path``'s, as numpy and OpenCV go by it;
    "" for one that :func:`clean_stale_temps` removes once its writer is gone)."""
    path = Path(path)
    tmp = path.with_name(tmp_name) if tmp_name else temp_beside(path, path.suffix if suffix is None else suffix)
    try:
        yield tmp
        if not tmp_name:  # a name of its own was made by mkstemp, 0600
            os.chmod(tmp, umask_mode())
        os.replace(tmp, path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError) and e.filename and Path(e.filename).name == tmp.name:
            e.filename = str(path)  # the error names the file being written, not its temporary name
        raise


def clean_stale_temps(path: Path) -> list[Path]:
    """Remove ``.NAME.<pid>.*.tmp`` files beside ``path`` left by a writer that was killed (its
    process is gone); a writer still running keeps its file.  Returns what was removed."""
    gone = []
    for tmp in path.parent.glob(f".{glob_escape(path.name)}.*.tmp"):
        pid = tmp.name[len(path.name) + 2:].split(".", 1)[0]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        try:
            tmp.unlink()
            gone.append(tmp)
        except OSError:
            pass
    return gone


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
