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
        with mp.get_context("spawn").Pool(min(self.workers, len(jobs)), initializer=init, initargs=initargs) as pool:
            yield from pool.imap(fn, jobs)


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
