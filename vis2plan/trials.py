"""Closed-loop trials as units of work: ``vis2plan eval`` and the success benchmarks on an executor.

A trial is a pure function of (run folder, eval settings, task, trial index, base seed): a worker
opens the run by its path (a shared filesystem on a cluster), builds the closed loop once per
(run, settings) and keeps the last two, so the rows of a success table can share workers. Trials
run with one torch thread wherever they run, so results do not depend on the backend or the number
of workers.
"""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import asdict, dataclass
from pathlib import Path

from grounding.closed_loop import RECORD_EVERY, TrialResult, run_trial, summarize


@dataclass(frozen=True)
class TrialJob:
    """One trial: ``cfg`` an :class:`~grounding.config.EvalConfig` (its method, controller, planner,
    retries and views say which row of a table it belongs to)."""

    run: str
    cfg: object
    task: object  # a sim.task.Task
    task_index: int
    trial: int
    seed: int
    record_every: int = 0
    goal_cache: str | None = None
    policy: str | None = None  # a policy checkpoint instead of the run's (a training candidate)


_LOOPS: OrderedDict = OrderedDict()  # (run, settings) -> (closed loop, goal world), this process's
_KEEP = 2


def _key(run: str | Path, cfg, policy: str | None = None) -> tuple:
    return str(Path(run).resolve()), json.dumps(asdict(cfg), sort_keys=True, default=str), policy


def prime(run: str | Path, cfg, loop) -> None:
    """Let this process's trials of (``run``, ``cfg``) use ``loop``, built already (with its
    progress bars, its errors said before any trial)."""
    from sim.world import make_world, world_name_of

    _LOOPS[_key(run, cfg)] = (loop, make_world(world_name_of(loop.play)))


def _loop(run: str, cfg, policy: str | None = None):
    key = _key(run, cfg, policy)
    if key not in _LOOPS:
        from sim.world import make_world, world_name_of
        from vis2plan.context import RunContext

        while len(_LOOPS) >= _KEEP:
            loop, world = _LOOPS.popitem(last=False)[1]
            loop.close()
            world.close()
        loop = RunContext(run).closed_loop(cfg.method, cfg.controller, cfg.planner, cfg=cfg, policy_path=policy)
        _LOOPS[key] = (loop, make_world(world_name_of(loop.play)))
    _LOOPS.move_to_end(key)
    return _LOOPS[key]


def trial(job: TrialJob) -> TrialResult:
    """Run one :class:`TrialJob` (the executor's unit)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        loop, goal_world = _loop(job.run, job.cfg, job.policy)
        return run_trial(loop, goal_world, job.task, job.task_index, job.trial, job.seed, job.record_every,
                         job.goal_cache)
    finally:
        torch.set_num_threads(threads)


def close_loops() -> None:
    """Close the loops this process keeps (the end of an in-process evaluation)."""
    while _LOOPS:
        loop, world = _LOOPS.popitem()[1]
        loop.close()
        world.close()


def trial_jobs(run: str | Path, cfg, tasks: list, trials: int, seed: int, keep_rollout: bool = True,
               record_every: int = RECORD_EVERY, goal_cache=None, policy: str | Path | None = None) -> list[TrialJob]:
    """Every trial of a table row, task by task."""
    run = str(Path(run).resolve())
    cache = str(goal_cache) if goal_cache is not None else None
    policy = str(Path(policy).resolve()) if policy is not None else None
    return [TrialJob(run, cfg, t, i, k, seed, record_every if keep_rollout and k == 0 else 0, cache, policy)
            for i, t in enumerate(tasks) for k in range(trials)]


def evaluate_rows(rows: dict, tasks: list, trials: int, executor=None, progress=None, keep_rollout: bool = True,
                  record_every: int = RECORD_EVERY) -> dict:
    """Each row's table (as :func:`grounding.closed_loop.summarize` gives it), every trial of every
    row a unit of ``executor`` (None: here, one after another). ``rows``: name -> (run folder,
    EvalConfig, base seed, goal cache or None[, a policy checkpoint instead of the run's]);
    ``progress(name, task, result)`` per trial, in order."""
    from executor import LocalExecutor

    executor = executor or LocalExecutor(1)
    jobs, owner = [], []
    for name, (run, cfg, seed, cache, *policy) in rows.items():
        js = trial_jobs(run, cfg, tasks, trials, seed, keep_rollout, record_every, cache, *policy)
        jobs += js
        owner += [name] * len(js)
    results = {name: [[] for _ in tasks] for name in rows}
    try:
        for name, job, r in zip(owner, jobs, executor.map(trial, jobs)):
            results[name][job.task_index].append(r)
            if progress:
                progress(name, job.task, r)
    finally:
        if executor.runs_here(len(jobs)):
            close_loops()
    return {name: summarize(tasks, res, keep_rollout) for name, res in results.items()}


def evaluate_run(run: str | Path, cfg, tasks: list, executor=None, progress=None, keep_rollout: bool = True,
                 goal_cache=None) -> dict:
    """``cfg.trials`` trials of every task with the run's closed loop of ``cfg`` on ``executor``."""
    rows = {"row": (run, cfg, cfg.seed, goal_cache)}
    return evaluate_rows(rows, tasks, cfg.trials, executor, (lambda _, t, r: progress(t, r)) if progress else None,
                         keep_rollout, cfg.record_every)["row"]


__all__ = ["TrialJob", "close_loops", "prime", "evaluate_rows", "evaluate_run", "trial", "trial_jobs"]
