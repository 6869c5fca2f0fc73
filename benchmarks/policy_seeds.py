"""How much closed-loop success depends on the policy's training seed.

The success table (success.py) evaluates one trained policy. This benchmark trains the
goal-conditioned policy again with other seeds, on the same play data, symbols, C and R, and
evaluates Vis2Plan-A* with each of them on the same trials as success.py (the same task seeds, so
the run's own policy reproduces success.py's vis2plan-astar row). It prints every seed's
per-task success, and the mean, standard deviation and range over seeds of the short- and
long-horizon averages, next to the targets (short >= 0.90, long >= 0.80).

Each seed's policy lives in RUN/policy-seeds/seed-S/, a run folder that links to RUN's play data,
symbols, frame cache, C and R and holds only its own policy (made with ``vis2plan train
--what policy --seed S``, its log beside it). A seed already trained there is reused. Seeds train
``--train-workers`` at a time (default ``--workers``), the machine's cores shared among them: on
2 cores one training with both threads ran at about 15 steps/s, two side by side at about 5 each,
so ``--train-workers 1`` is the faster choice there.

    python benchmarks/policy_seeds.py [--run runs/bench-grounding] [--seeds 0,1,2] [--trials 20]
"""

from __future__ import annotations

import argparse

import numpy as np

from common import DEFAULT_RUN, parse_seeds, seed_runs, trained_run
from executor import make_executor
from success import evaluate_table, row_settings
from vis2plan.context import RunContext

TARGETS = {"short": 0.90, "long": 0.80}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=DEFAULT_RUN, help=f"the trained run (default {DEFAULT_RUN}, made if missing)")
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated training seeds of the policy")
    ap.add_argument("--trials", type=int, default=20, help="trials per task (default 20, as success.py)")
    ap.add_argument("--tasks", default="short,long", help="short, long or task names (default short,long)")
    ap.add_argument("--workers", type=int, default=None,
                    help="trials run in parallel: local processes (default 2), or with --ray the trials in flight "
                         "(default: the cluster's CPUs)")
    ap.add_argument("--ray", nargs="?", const="auto", default=None, metavar="ADDRESS",
                    help="run the trials on a Ray cluster (HOST:PORT, auto or local; default $VIS2PLAN_RAY)")
    ap.add_argument("--train-workers", type=int, default=None,
                    help="trainings in parallel, the cores shared among them (default --workers, else 2)")
    args = ap.parse_args()
    seeds = parse_seeds(args.seeds)
    run = trained_run(args.run)
    dirs = seed_runs(run.path, seeds, args.train_workers or args.workers or 2, args.ray)

    tasks = RunContext(run.path).tasks(args.tasks)
    # success.py's own vis2plan-astar row, on its trial seeds (base 0), once per policy
    rows = {s: row_settings("vis2plan-astar", dirs[s]) for s in seeds}
    with make_executor(args.workers, args.ray, local_workers=2) as ex:
        table = evaluate_table(rows, tasks, args.trials, ex, lambda s: f"seed {s}")
    for s, per_task in table.items():
        avg = {h: np.mean([r["success_rate"] for r in per_task if r["horizon"] == h] or [np.nan]) for h in TARGETS}
        print(f"seed {s}: short {avg['short']:.2f}  long {avg['long']:.2f}", flush=True)

    print(f"\nVis2Plan-A* success per task and policy training seed ({args.trials} trials each, the same trials):")
    print(f"{'task':22s}" + "".join(f"{'seed ' + str(s):>9s}" for s in seeds) + f"{'mean':>9s}")
    for i, task in enumerate(tasks):
        vals = [table[s][i]["success_rate"] for s in seeds]
        print(f"{task.name:22s}" + "".join(f"{v:>9.2f}" for v in vals) + f"{np.mean(vals):>9.2f}")
    for h, target in TARGETS.items():
        idx = [i for i, t in enumerate(tasks) if t.horizon == h]
        if not idx:
            continue
        avgs = np.array([np.mean([table[s][i]["success_rate"] for i in idx]) for s in seeds])
        print(f"{h + ' average':22s}" + "".join(f"{v:>9.2f}" for v in avgs) + f"{avgs.mean():>9.2f}")
        sd = avgs.std(ddof=1) if len(avgs) > 1 else float("nan")
        print(f"  {h}: mean {avgs.mean():.3f}, sd over seeds {sd:.3f}, range {avgs.min():.2f}-{avgs.max():.2f}; "
              f"target >= {target:.2f}: met by {int((avgs >= target).sum())} of {len(avgs)} seeds")


if __name__ == "__main__":
    main()
