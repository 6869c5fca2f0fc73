"""The Ray backend of :mod:`executor`: units as Ray tasks on a running cluster (or a private one).

Each unit is one task of one CPU. A task lost with its worker or node is run again elsewhere
(``retries`` times, Ray's own task retry), so a run finishes complete, or fails naming the unit it
lost; results are fetched in the jobs' order, at most ``workers`` units in flight, a new one sent
as soon as any finishes. A worker process builds a map's ``init`` once (the ``initargs`` go
through the object store once, not with every task). Units of a module that is not installed (a
benchmark script, ``__main__``) are loaded by the script's path, like the data: workers need the
installed toolkit and the shared paths. A unit's thread pools are a local process's (the driver's
``OMP_NUM_THREADS``, else the node's cores), not the single thread Ray gives a task of one CPU.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
import uuid

from executor import Executor, ExecutorError

#: packages a worker imports itself (the toolkit, installed on every node); others go by value
INSTALLED = {"sim", "track", "symbolize", "pddl_out", "planners", "grounding", "vis2plan", "executor"}
#: environment a worker needs as the driver has it (MuJoCo's offscreen GL backend; the driver's
#: thread count, if it sets one, else a unit's pools have the node's cores as a local process's do)
PASSED_ENV = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "OMP_NUM_THREADS")

try:
    import ray
except ImportError:  # said as a one-line error when the backend is asked for
    ray = None

_done_init: dict = {"token": None}  # this worker process's map whose init has run


def _by_path(f):
    """``f`` itself if a worker can import it by name (the installed toolkit, a library), else where
    to load it from: a script (a benchmark, ``__main__``) is read by its path, as the data are,
    its folder first on sys.path as when it is run, so that its init and units share its globals."""
    if f is None:
        return None
    mod = sys.modules.get(getattr(f, "__module__", None) or "")
    if mod is None or mod.__name__.split(".")[0] in INSTALLED or not getattr(mod, "__file__", None):
        return f
    path = os.path.abspath(mod.__file__)
    if "site-packages" in path or "dist-packages" in path:
        return f
    return ("by-path", path, mod.__name__, f.__qualname__)


def _resolve(ref):
    if not isinstance(ref, tuple):
        return ref
    import importlib.util

    _, path, name, qualname = ref
    if name == "__main__":  # a script run as the driver: here a module like any other, not run
        name = "__vis2plan_driver__"
    mod = sys.modules.get(name)
    if mod is None or os.path.abspath(getattr(mod, "__file__", "")) != path:
        folder = os.path.dirname(path)
        if folder not in sys.path:
            sys.path.insert(0, folder)
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    out = mod
    for part in qualname.split("."):
        out = getattr(out, part)
    return out


def _threads(n: int) -> None:
    """This worker's thread pools as a local process has them (Ray gives a task of one CPU a single
    BLAS/OpenMP thread, which made a closed-loop trial 12-17 % slower than in a local process):
    libraries loaded already are set, those loaded later read the environment."""
    os.environ["OMP_NUM_THREADS"] = str(n)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(n)


def _unit(token: str, env: dict, init, initargs, fn, job):
    os.environ.update(env)  # before the unit imports what reads it (MuJoCo its GL backend)
    _threads(int(env.get("OMP_NUM_THREADS") or os.cpu_count() or 1))  # every unit: Ray resets it per task
    if init is not None and _done_init["token"] != token:
        _resolve(init)(*initargs)
        _done_init["token"] = token
    return _resolve(fn)(job)


def _reachable(address: str) -> None:
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise ExecutorError(f"--ray {address}: expected HOST:PORT of a cluster's head (e.g. 127.0.0.1:6379), "
                            "auto or local")
    try:
        socket.create_connection((host, int(port)), timeout=3).close()
    except OSError as e:
        raise ExecutorError(f"cannot reach a Ray cluster at {address} ({e.strerror or e}); start its head "
                            "with `ray start --head --port PORT` there") from None


class RayExecutor(Executor):
    """Units as Ray tasks; ``address`` HOST:PORT, ``auto`` or ``local`` (see :mod:`executor`)."""

    name = "ray"

    def __init__(self, address: str, workers: int | None = None, retries: int = 3):
        if ray is None:
            raise ExecutorError("Ray is not installed: pip install 'vis2plan[ray]' (or run without --ray)")
        self.address, self.retries = address, int(retries)
        self._owns = False
        # passed with every task rather than as a runtime_env, which would cost every job fresh
        # worker processes instead of the node's idle ones
        self.env = {k: os.environ[k] for k in PASSED_ENV if k in os.environ}
        if not ray.is_initialized():
            kw = dict(include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
            try:
                if address == "local":
                    ray.init(num_cpus=workers or os.cpu_count(), **kw)
                else:
                    if address != "auto":
                        _reachable(address)
                    ray.init(address=address, **kw)
            except ConnectionError as e:
                where = "on this machine (--ray auto)" if address == "auto" else f"at {address}"
                raise ExecutorError(f"no running Ray cluster found {where}: start one with `ray start --head`, "
                                    f"or give its address ({str(e).splitlines()[0]})") from None
            self._owns = True
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.workers = int(workers) if workers else max(1, cpus)

    def describe(self) -> dict:
        return {"backend": self.name, "address": self.address, "workers": self.workers}

    def map(self, fn, jobs, init=None, initargs=()):
        jobs = list(jobs)
        fn, init = _by_path(fn), _by_path(init)
        token = uuid.uuid4().hex
        args = ray.put(tuple(initargs)) if init is not None else ()
        task = ray.remote(_unit).options(num_cpus=1, max_retries=self.retries, retry_exceptions=False)
        # a new unit goes out as soon as any finishes (not the oldest: trials differ in length, and
        # waiting on the oldest would leave a worker idle); results still come back in order, the
        # finished ones ahead of it held here, at most `window` jobs ahead
        window = max(4 * self.workers, 8)
        pending: dict = {}  # ref -> index, running or queued on the cluster
        done: dict = {}  # index -> ref, finished ahead of the next one to yield
        nxt = emit = 0
        try:
            while emit < len(jobs):
                while nxt < len(jobs) and len(pending) < self.workers and nxt - emit < window:
                    pending[task.remote(token, self.env, init, args, fn, jobs[nxt])] = nxt
                    nxt += 1
                if emit in done:
                    yield self._get(emit, jobs[emit], done.pop(emit))
                    emit += 1
                    continue
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    done[pending.pop(ref)] = ref
        finally:
            for ref in pending:  # stopped early (an error, the caller gone): nothing left running
                ray.cancel(ref, force=True)

    def _get(self, i: int, job, ref):
        try:
            return ray.get(ref)
        except ray.exceptions.RayTaskError as e:  # the unit's own error, raised here as itself
            cause = getattr(e, "cause", None)
            if isinstance(cause, Exception):
                raise cause from None
            raise ExecutorError(f"unit {i} ({_short(job)}) failed: {str(e).splitlines()[0]}") from None
        except ray.exceptions.RayError as e:
            raise ExecutorError(f"unit {i} ({_short(job)}) was lost ({type(e).__name__}) after "
                                f"{self.retries} retries") from None

    def close(self) -> None:
        if self._owns and ray.is_initialized():
            ray.shutdown()
        self._owns = False


def _short(job) -> str:
    text = repr(job)
    return text if len(text) <= 80 else text[:77] + "..."
