"""Units for the executor tests: importable by the spawned processes (its folder is on sys.path),
sent by value to Ray's workers."""

import os
import time

_STATE = {}


def init(tag):
    _STATE["tag"] = tag
    _STATE["inits"] = _STATE.get("inits", 0) + 1


def unit(x):
    if x == "bad":
        raise ValueError("a bad job")
    time.sleep(0.01 * (x % 3))  # finishing out of order
    return x, _STATE["tag"], os.getpid(), _STATE["inits"]


def threads(_):
    """The unit's thread pools: the environment's OMP_NUM_THREADS and what the loaded BLAS use."""
    import numpy  # noqa: F401  (its BLAS loaded)
    from threadpoolctl import threadpool_info

    return os.environ.get("OMP_NUM_THREADS"), sorted({p["num_threads"] for p in threadpool_info()})


def sleepy(folder):
    """Says its pid (a file in ``folder``) and sleeps: a long unit to kill the driver under."""
    from pathlib import Path

    (Path(folder) / f"{os.getpid()}.pid").write_text("")
    time.sleep(60)
    return os.getpid()


def bad_init(tag):
    raise ValueError(f"the worker cannot start ({tag})")


_LOCKS = []


def locking(x):
    """A unit that makes a process-shared lock and keeps it, as tqdm's first bar does."""
    import multiprocessing

    if not _LOCKS:
        _LOCKS.append(multiprocessing.RLock())
    return x
