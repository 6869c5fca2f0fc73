"""The success table (the paper's Table 1) in our kitchen, all in one run.

Rows: direct (policy only, final goal image), GSR, UVD-graph and Vis2Plan with A* and with Fast
Downward, all with the learned policy, and Vis2Plan with the privileged oracle controller (for
diagnosis). >= 20 trials per task by default, the paper's tasks, seeded perturbations of the
paper's initial state; success by the simulator's predicates (400 / 1400 steps, subgoals in order).
Targets for Vis2Plan with the learned policy: short-horizon average >= 0.90, long >= 0.80.

    python benchmarks/success.py [--run runs/bench-grounding] [--trials 20] [--rows all]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from common import DEFAULT_RUN, trained_run
from grounding.closed_loop import evaluate
from sim import select_tasks
from vis2plan.cli import build_loop

ROWS = {
    "direct": ("direct", "learned", "astar"),
    "gsr": ("gsr", "learned", "astar"),
    "uvd": ("uvd", "learned", "astar"),
    "vis2plan-astar": ("vis2plan", "learned", "astar"),
    "vis2plan-fd": ("vis2plan", "learned", "fast-downward"),
    "vis2plan-oracle": ("vis2plan", "oracle", "astar"),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=DEFAULT_RUN)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--tasks", default="short,long")
    ap.add_argument("--rows", default="all", help=f"comma-separated subset of {','.join(ROWS)}")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    run = trained_run(args.run)
    tasks = select_tasks(args.tasks)
    names = list(ROWS) if args.rows == "all" else args.rows.split(",")
    table = {}
    for name in names:
        method, controller, planner = ROWS[name]
        t0 = time.perf_counter()
        loop = build_loop(run, method, controller, planner)
        res = evaluate(loop, tasks, args.trials, args.seed, keep_rollout=False)
        table[name] = res["tasks"]
        short = [r["success_rate"] for r in res["tasks"] if r["horizon"] == "short"]
        long = [r["success_rate"] for r in res["tasks"] if r["horizon"] == "long"]
        print(f"{name:16s} short {np.mean(short) if short else float('nan'):.2f}  long "
              f"{np.mean(long) if long else float('nan'):.2f}   ({time.perf_counter() - t0:.0f} s)", flush=True)
    print(f"\nsuccess rate per task ({args.trials} trials each; 'oracle' = privileged scripted controller):")
    header = f"{'task':22s}" + "".join(f"{n:>17s}" for n in names)
    print(header)
    for i, task in enumerate(tasks):
        print(f"{task.name:22s}" + "".join(f"{table[n][i]['success_rate']:>17.2f}" for n in names))
    for h in ("short", "long"):
        idx = [i for i, t in enumerate(tasks) if t.horizon == h]
        if idx:
            print(f"{h + ' average':22s}" + "".join(f"{np.mean([table[n][i]['success_rate'] for i in idx]):>17.2f}"
                                                   for n in names))
    print("subgoal rate (long tasks):")
    for n in names:
        sel = [r["subgoal_rate"] for r in table[n] if r["horizon"] == "long"]
        if sel:
            print(f"  {n:16s} {np.mean(sel):.2f}")


if __name__ == "__main__":
    main()
