"""A cache of expensive results outside the work tree (trained policies, benchmark runs, their
evaluations), in ``$VIS2PLAN_CACHE`` (default ``~/.cache/vis2plan``).

Every entry is named by a digest of what made it (its inputs' bytes, the code's, the settings), so
an entry whose inputs or code changed is never found again, only orphaned. Entries are written
whole or not at all (a folder appears under its name only once complete). Nothing depends on the
cache being there: a missing entry is made again.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from grounding.data import code_bytes

_FILE_DIGESTS: dict[tuple, str] = {}


def cache_root() -> Path:
    """``$VIS2PLAN_CACHE``, else ``~/.cache/vis2plan``."""
    return Path(os.environ.get("VIS2PLAN_CACHE") or Path.home() / ".cache" / "vis2plan")


def file_digest(path: str | Path) -> str:
    """The SHA-1 of a file's bytes (remembered for the process by path, size and modification time)."""
    p = Path(path).resolve()
    st = p.stat()
    key = (str(p), st.st_size, st.st_mtime_ns)
    if key not in _FILE_DIGESTS:
        h = hashlib.sha1()
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(1 << 22), b""):
                h.update(block)
        _FILE_DIGESTS[key] = h.hexdigest()
    return _FILE_DIGESTS[key]


def source_digest(*paths: str | Path, exclude: tuple[str, ...] = ()) -> str:
    """A digest of the Python sources under ``paths`` (files or package folders, relative to the
    toolkit's root), but those whose relative path starts with one of ``exclude``; of their code
    only (:func:`code_bytes`), not their comments and docstrings."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha1()
    for p in paths:
        base = root / p
        files = [base] if base.is_file() else sorted(base.rglob("*.py"))
        for f in files:
            rel = f.relative_to(root).as_posix()
            if any(rel.startswith(e) for e in exclude):
                continue
            h.update(rel.encode())
            h.update(code_bytes(f))
    return h.hexdigest()


def digest(value) -> str:
    """A short digest of a JSON-able value (the name of a cache entry)."""
    return hashlib.sha1(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:16]


def entry(kind: str, key: str) -> Path:
    """The folder of entry ``key`` of ``kind`` (which may not exist)."""
    return cache_root() / kind / key


def store(kind: str, key: str, files: dict[str, Path | bytes | str]) -> Path:
    """Entry ``key`` of ``kind`` made from ``files`` (name -> a file to copy, or its contents),
    atomically: written beside it first, then renamed into place."""
    final = entry(kind, key)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=final.parent))
    try:
        for name, value in files.items():
            if isinstance(value, Path):
                shutil.copyfile(value, tmp / name)
            else:
                (tmp / name).write_bytes(value.encode() if isinstance(value, str) else value)
        if final.exists():  # made meanwhile by another process: the same inputs, the same entry
            shutil.rmtree(tmp)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


__all__ = ["cache_root", "digest", "entry", "file_digest", "source_digest", "store"]
