"""Selection by validation rollouts: the part of the policy's training that keeps, of the
checkpoints :attr:`~grounding.config.PolicyConfig.select` names (of each of the
:attr:`~grounding.config.PolicyConfig.select_seeds` candidates trained), the one with the best
closed-loop success from validation initial states (trial-seed base ``select_seed``, never the
benchmarks' base 0), as robomimic keeps the checkpoint with the best rollout success. Rollouts
are Vis2Plan-A* with the run's C and R, on an executor (in parallel); their time counts as
training time.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import replace

import numpy as np

from vis2plan.rundir import RunDir, RunError, atomic_write

#: ``models/`` file of the last checkpoint (of the first candidate, the recipe's own seed), kept
#: beside the policy when selection chose another: what training without selection would have
#: given, so that selection's own benefit can be measured on the same trainings
#: (benchmarks/policy_seeds.py --last) instead of training twice
LAST_POLICY = "policy-last.pt"


def check_selectable(run: RunDir, what: list[str]) -> None:
    """A :class:`RunError` unless the run will have C and R by the time the policy is trained."""
    later = what[:what.index("policy")] if "policy" in what else []
    missing = [m for m in ("predictor", "reachability") if not run.model_path(m).exists() and m not in later]
    if missing:
        raise RunError(f"--select rolls the policy out with the run's predictor and reachability: train "
                       f"{' and '.join(missing)} first (e.g. --what predictor,reachability,policy)")


def select_policy(run: RunDir, candidates: list, executor=None, progress=None) -> tuple[tuple[int, int], dict]:
    """((the chosen candidate's index, its step), a report for the metrics) among the
    ``snapshots`` of every candidate (a :class:`~grounding.policy.training.TrainedPolicy` each,
    trained with the seeds of ``cfg.candidate_seeds()``); ``progress(key, task, result)`` per rollout."""
    from grounding.policy import policy_bytes
    from vis2plan.context import RunContext
    from vis2plan.trials import evaluate_rows

    cfg = candidates[0].cfg
    keys = [(j, st) for j, tr in enumerate(candidates) for st in sorted(tr.snapshots)]
    folder = run.models / "selection"
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        paths = {}
        for j, st in keys:
            paths[j, st] = folder / f"policy-{j}-step-{st}.pt"
            atomic_write(paths[j, st], policy_bytes(candidates[j], st))
        ctx = RunContext(run)
        tasks = ctx.tasks(cfg.select_tasks)
        ecfg = replace(ctx.eval_config(), method="vis2plan", controller="learned", planner="astar")
        rows = {k: (run.path, ecfg, cfg.select_seed, run.goal_cache, paths[k]) for k in keys}
        res = evaluate_rows(rows, tasks, cfg.select_trials, executor, progress, keep_rollout=False)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    success = {k: float(np.mean([r["success_rate"] for r in res[k]["tasks"]])) for k in keys}
    subgoal = {k: float(np.mean([r["subgoal_rate"] for r in res[k]["tasks"]])) for k in keys}
    # ties: the higher subgoal rate, then the later step, then the earlier candidate
    chosen = max(keys, key=lambda k: (success[k], subgoal[k], k[1], -k[0]))
    report = {"steps": [st for _, st in keys], "seeds": [candidates[j].cfg.seed for j, _ in keys],
              "success": [success[k] for k in keys], "subgoal": [subgoal[k] for k in keys],
              "chosen": chosen[1], "chosen_seed": candidates[chosen[0]].cfg.seed,
              "tasks": [t.name for t in tasks], "trials": cfg.select_trials,
              "seed_base": cfg.select_seed, "seconds": time.perf_counter() - t0}
    return chosen, report


__all__ = ["LAST_POLICY", "check_selectable", "select_policy"]
