"""Selection by validation rollouts: the part of the policy's training that keeps, of the
checkpoints :attr:`~grounding.config.PolicyConfig.select` names, the one with the best closed-loop
success from validation initial states (trial-seed base ``select_seed``, never the benchmarks' base
0), as robomimic keeps the checkpoint with the best rollout success. Rollouts are Vis2Plan-A* with
the run's C and R, on an executor (in parallel); their time counts as training time.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import replace

import numpy as np

from vis2plan.rundir import RunDir, RunError, atomic_write

#: ``models/`` file of the last checkpoint, kept beside the policy when selection chose an earlier
#: one: what training without selection would have given, so that selection's own benefit can be
#: measured on the same trainings (benchmarks/policy_seeds.py --last) instead of training twice
LAST_POLICY = "policy-last.pt"


def check_selectable(run: RunDir, what: list[str]) -> None:
    """A :class:`RunError` unless the run will have C and R by the time the policy is trained."""
    later = what[:what.index("policy")] if "policy" in what else []
    missing = [m for m in ("predictor", "reachability") if not run.model_path(m).exists() and m not in later]
    if missing:
        raise RunError(f"--select rolls the policy out with the run's predictor and reachability: train "
                       f"{' and '.join(missing)} first (e.g. --what predictor,reachability,policy)")


def select_policy(run: RunDir, trained, executor=None, progress=None) -> tuple[int, dict]:
    """(the chosen step, a report for the metrics) among ``trained.snapshots`` (a
    :class:`~grounding.policy.training.TrainedPolicy`); ``progress(step, task, result)`` per rollout."""
    from grounding.policy import policy_bytes
    from vis2plan.context import RunContext
    from vis2plan.trials import evaluate_rows

    cfg = trained.cfg
    steps = sorted(trained.snapshots)
    folder = run.models / "selection"
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    try:
        paths = {}
        for st in steps:
            paths[st] = folder / f"policy-step-{st}.pt"
            atomic_write(paths[st], policy_bytes(trained, st))
        ctx = RunContext(run)
        tasks = ctx.tasks(cfg.select_tasks)
        ecfg = replace(ctx.eval_config(), method="vis2plan", controller="learned", planner="astar")
        rows = {st: (run.path, ecfg, cfg.select_seed, run.goal_cache, paths[st]) for st in steps}
        res = evaluate_rows(rows, tasks, cfg.select_trials, executor, progress, keep_rollout=False)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    success = {st: float(np.mean([r["success_rate"] for r in res[st]["tasks"]])) for st in steps}
    subgoal = {st: float(np.mean([r["subgoal_rate"] for r in res[st]["tasks"]])) for st in steps}
    chosen = max(steps, key=lambda st: (success[st], subgoal[st], st))
    report = {"steps": steps, "success": [success[s] for s in steps], "subgoal": [subgoal[s] for s in steps],
              "chosen": chosen, "tasks": [t.name for t in tasks], "trials": cfg.select_trials,
              "seed_base": cfg.select_seed, "seconds": time.perf_counter() - t0}
    return chosen, report


__all__ = ["LAST_POLICY", "check_selectable", "select_policy"]
