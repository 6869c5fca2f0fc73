"""Where the toolkit's units of work run: local processes (the default) or a Ray cluster.

A unit is a pure function of its job (settings, seed, index), importable by name; the driver
(the command) writes what units return, in job order, so an artifact does not depend on the
backend or the number of workers. Workers get what they need by path (the play file, the run
folder): on one machine that is the local disk, on a cluster a filesystem every node mounts at the
same path. Only jobs and results travel (through pipes, or Ray's object store); a worker's
``init`` (a simulator, a tracker, a run's models) is built once per worker process.

    with make_executor(workers=2, ray=None) as ex:       # local processes
        for result in ex.map(fn, jobs, init, initargs):  # in the jobs' order
            ...

``ray``: an address (``HOST:PORT`` of a running cluster's head), ``auto`` (the cluster this
machine belongs to, as ``ray start`` left it) or ``local`` (a private Ray instance on this
machine, for trying it out); None reads ``VIS2PLAN_RAY`` and, if that is unset, runs locally.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from typing import Callable, Iterable, Iterator

#: the environment variable that selects Ray when a command's ``--ray`` is not given
RAY_ENV = "VIS2PLAN_RAY"


class ExecutorError(Exception):
    """A backend that cannot be used (Ray missing, a cluster unreachable), or a unit lost for good."""


class Executor:
    """The seam: ``map`` runs ``fn`` on every job and yields the results in the jobs' order."""

    name = "executor"
    workers = 1

    def map(self, fn: Callable, jobs: Iterable, init: Callable | None = None, initargs: tuple = ()) -> Iterator:
        raise NotImplementedError

    def runs_here(self, n_jobs: int) -> bool:
        """Whether ``n_jobs`` units would run in this process, one after another (a caller may then
        use what it already has built instead of ``init``)."""
        return False

    def describe(self) -> dict:
        return {"backend": self.name, "workers": self.workers}

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


#: a local worker's ``init`` failure, raised by each of its units (see :func:`_start_worker`)
_INIT_ERROR: BaseException | None = None


def _start_worker(parent: int, init: Callable | None, initargs: tuple) -> None:
    """A local worker's start: on Linux it is killed when the process that started it dies (a pool
    whose command was SIGKILLed ran its unit on to the end, tens of seconds), then ``init``. An
    ``init`` that fails is kept, not raised: a pool replaces a worker that dies starting, forever
    (hundreds of tracebacks and no end); its units raise the error instead, and the command says it."""
    global _INIT_ERROR
    import sys

    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
        if os.getppid() != parent:  # it died before the request was made
            os._exit(1)
    if init is not None:
        try:
            init(*initargs)
        except Exception as e:  # noqa: BLE001 - whatever it is, the units say it
            _INIT_ERROR = e


def _run_unit(fn_job: tuple):
    """``fn(job)`` in a local worker, or the error its ``init`` raised."""
    fn, job = fn_job
    if _INIT_ERROR is not None:
        raise _INIT_ERROR
    return fn(job)


class LocalExecutor(Executor):
    """``workers`` spawned processes on this machine (one process: everything in this one)."""

    name = "local"

    def __init__(self, workers: int = 1):
        if workers < 1:
            raise ExecutorError(f"workers must be at least 1, not {workers}")
        self.workers = int(workers)

    def runs_here(self, n_jobs: int) -> bool:
        return self.workers <= 1 or n_jobs <= 1

    def map(self, fn, jobs, init=None, initargs=()):
        jobs = list(jobs)
        if self.runs_here(len(jobs)):
            if init is not None:
                init(*initargs)
            yield from map(fn, jobs)
            return
        # spawn, not fork: a fresh GL context and no inherited threads per process
        with mp.get_context("spawn").Pool(min(self.workers, len(jobs)), initializer=_start_worker,
                                          initargs=(os.getpid(), init, initargs)) as pool:
            yield from pool.imap(_run_unit, [(fn, job) for job in jobs])
            # let the workers exit, not be terminated: a terminated worker never unlinks the
            # semaphores it made (tqdm's lock, say), and the resource tracker warns of them at exit
            pool.close()
            pool.join()


def ray_address(ray: str | None) -> str | None:
    """The Ray address a command runs on: ``ray`` if given, else ``$VIS2PLAN_RAY`` (None: local)."""
    if ray is None:
        ray = os.environ.get(RAY_ENV) or None
    return ray


def make_executor(workers: int | None = 1, ray: str | None = None, local_workers: int = 1) -> Executor:
    """The backend a command runs its units on: Ray at ``ray`` (see the module's doc; ``workers``
    then caps the units in flight, None meaning the cluster's CPUs), else ``workers`` local
    processes (None: ``local_workers``)."""
    address = ray_address(ray)
    if address is None:
        return LocalExecutor(workers or local_workers)
    from executor.ray_backend import RayExecutor

    return RayExecutor(address, workers)


__all__ = ["Executor", "ExecutorError", "LocalExecutor", "RAY_ENV", "make_executor", "ray_address"]
