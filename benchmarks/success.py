"""The success table (the paper's Table 1) in our kitchen or in LIBERO, all in one run.

Rows: direct (policy only, final goal image), GSR, UVD-graph and Vis2Plan with A* and with Fast
Downward (LAMA-first, whose plans may be longer than the shortest, and optimal A* with LM-cut), all
with the learned policy (which withdraws the hand and tries again when no new state
is reached for 160 steps), Vis2Plan without those retries (an ablation), and Vis2Plan with the
privileged oracle controller (for diagnosis). >= 20 trials per task by default, the paper's tasks,
seeded perturbations of the paper's initial state; success by the simulator's predicates (400 / 1400
steps, subgoals in order).
Targets for Vis2Plan with the learned policy: short-horizon average >= 0.90, long >= 0.80.

``--goals final``: each task given by its final goal image only (the method finds the stages and
their order, success is the final state by the predicates, the subgoal rate the stages reached in
any order); ``--goals stages,final`` prints both tables, the same trials for both.
The figures are one trained policy's; policy_seeds.py shows how they spread over training seeds.

``--world libero``: the same in LIBERO's KITCHEN_SCENE9 (its own simulator and BDDL predicates,
600 / 2000 steps at 20 Hz), on the LIBERO benchmark run (120 episodes of LIBERO play), by default
the rows the paper reports (direct, GSR, UVD-graph, Vis2Plan with A* and Fast Downward, and the
oracle), printed beside the paper's own figures. Targets there: short >= 0.85, long >= 0.65.

    python benchmarks/success.py [--world kitchen|libero] [--run RUN] [--trials 20] [--rows all]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from executor import make_executor
from sim.libero.tasks import PAPER_TABLE, paper_average
from vis2plan.context import RunContext
from vis2plan.trials import evaluate_rows

from common import add_trial_args, default_run, parse_seeds, seed_runs, trained_run

# name: (method, controller, planner, retry after N steps without progress; None: the loop's default)
ROWS = {
    "direct": ("direct", "learned", "astar", None),
    "gsr": ("gsr", "learned", "astar", None),
    "uvd": ("uvd", "learned", "astar", None),
    "vis2plan-astar": ("vis2plan", "learned", "astar", None),
    "vis2plan-fd": ("vis2plan", "learned", "fast-downward", None),  # LAMA-first: satisficing, not shortest
    "vis2plan-fd-opt": ("vis2plan", "learned", "fast-downward-opt", None),  # A* with LM-cut: shortest plans
    "vis2plan-noretry": ("vis2plan", "learned", "astar", 0),  # ablation: the hand never withdraws to retry
    "vis2plan-oracle": ("vis2plan", "oracle", "astar", None),
}


#: the rows each world's table has by default ("all": every row of ROWS)
DEFAULT_ROWS = {"kitchen": "all",
                "libero": "direct,gsr,uvd,vis2plan-astar,vis2plan-fd,vis2plan-oracle"}
def row_settings(name: str, run_path, views: int | None = None, seed: int = 0, goals: str | None = None) -> tuple:
    """Row ``name`` of the table as :func:`vis2plan.trials.evaluate_rows` takes it: (run folder, its
    eval settings with the row's method, controller, planner and retries, trial seed, goal cache);
    ``goals``: how the tasks' goals are given (default: the eval default, their stages)."""
    from dataclasses import replace

    method, controller, planner, retry = ROWS[name]
    ctx = RunContext(run_path)
    cfg = replace(ctx.eval_config(), method=method, controller=controller, planner=planner,
                  **{k: v for k, v in (("retry_after", retry), ("views", views), ("goals", goals)) if v is not None})
    return str(run_path), cfg, seed, ctx.run.goal_cache


def evaluate_table(rows: dict, tasks: list, trials: int, executor, label=str) -> dict:
    """Every trial of every row (``rows``: key -> :func:`row_settings`) on ``executor``; each row's
    averages are printed as its last trial comes in. Returns key -> per-task rows."""
    total = {k: len(tasks) * trials for k in rows}
    t0 = time.perf_counter()

    def progress(key, task, result):
        total[key] -= 1
        if not total[key]:
            print(f"{label(key):32s} done at {time.perf_counter() - t0:.0f} s", flush=True)

    res = evaluate_rows(rows, tasks, trials, executor, progress, keep_rollout=False)
    return {k: v["tasks"] for k, v in res.items()}


def _average(rows: list[dict], horizon: str, key: str = "success_rate") -> float:
    sel = [r[key] for r in rows if r["horizon"] == horizon]
    return float(np.mean(sel)) if sel else float("nan")


def _spread(values: list[float]) -> str:
    """``mean +- sd`` over policy seeds (the sd with n - 1; none for one seed)."""
    v = np.asarray(values, float)
    return f"{v.mean():.2f}" if len(v) == 1 else f"{v.mean():.2f}+-{v.std(ddof=1):.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="kitchen", choices=sorted(DEFAULT_ROWS),
                    help="the world of the benchmark run (default kitchen)")
    ap.add_argument("--run", default=None, help="a trained run (default: the world's benchmark run, made if missing)")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--tasks", default="short,long")
    ap.add_argument("--rows", default=None, help=f"all, or comma-separated rows of {','.join(ROWS)} "
                                                 "(default: the world's, see DEFAULT_ROWS)")
    ap.add_argument("--seed", type=int, default=0, help="base seed of the trials' initial states (default 0)")
    ap.add_argument("--goals", default="stages", metavar="MODE[,MODE]",
                    help="how the tasks' goals are given: stages (their stages' goal images in order, the default), "
                         "final (the final goal image only), or stages,final for both tables on the same trials")
    ap.add_argument("--policy-seeds", default=None, metavar="S,S,...",
                    help="evaluate every learned row with the policy of each of these training seeds (trained "
                         "into RUN/policy-seeds/seed-S where missing) and print each seed's figures and their "
                         "mean +- sd: the evaluation protocol's headline (default: the run's own policy only)")
    ap.add_argument("--train-workers", type=int, default=1, help="policy trainings in parallel (default 1)")
    ap.add_argument("--views", type=int, default=None,
                    help="test-time augmentation of the learned policy (default: the eval default)")
    ap.add_argument("--json", metavar="FILE", help="also write every row's figures per task and policy seed, with "
                                                   "the command, the machine and the commit (render_results.py "
                                                   "renders it into docs/results.md)")
    add_trial_args(ap, "; results do not depend on it")
    args = ap.parse_args()
    modes = parse_goals(args.goals)
    if args.json and not Path(args.json).resolve().parent.is_dir():
        raise SystemExit(f"--json {args.json}: its directory does not exist")
    run = trained_run(args.run or default_run(args.world), world=args.world)
    ctx = RunContext(run.path)
    ctx.check_world(args.world)
    tasks = ctx.tasks(args.tasks)
    rows_spec = args.rows or DEFAULT_ROWS[args.world]
    names = list(ROWS) if rows_spec == "all" else rows_spec.split(",")
    unknown = [n for n in names if n not in ROWS]
    if unknown:
        raise SystemExit(f"unknown row {unknown[0]!r}; rows are {', '.join(ROWS)}")
    seeds = parse_seeds(args.policy_seeds, "--policy-seeds") if args.policy_seeds else [None]
    dirs = seed_runs(run.path, seeds, args.train_workers, args.ray) if seeds != [None] else {None: run.path}
    cfg = ctx.eval_config()
    print(f"{args.world}: {run.path}, budgets {cfg.budget_short} / {cfg.budget_long} steps, {args.trials} trials "
          f"per task, trial seed {args.seed}"
          + (f", policy seeds {','.join(map(str, seeds))}" if seeds != [None] else ""), flush=True)
    # a learned row once per policy seed, the oracle (no policy) once
    keys = [(n, s, g) for g in modes for n in names for s in (seeds if ROWS[n][1] == "learned" else seeds[:1])]
    rows = {(n, s, g): row_settings(n, dirs[s], args.views, args.seed, g) for n, s, g in keys}

    def label(key):
        n, s, g = key
        return ((f"{n} (policy seed {s})" if s is not None and ROWS[n][1] == "learned" else n)
                + (f", {g} goals" if len(modes) > 1 else ""))

    t0 = time.perf_counter()
    with make_executor(args.workers, args.ray, local_workers=2) as ex:
        done = evaluate_table(rows, tasks, args.trials, ex, label)
    tables: dict[str, dict] = {g: {n: {} for n in names} for g in modes}  # goals -> row -> policy seed -> per task
    for (name, s, g), per_task in done.items():
        tables[g][name][s] = per_task
        print(f"{label((name, s, g)):32s} short {_average(per_task, 'short'):.2f}  long {_average(per_task, 'long'):.2f}")
    print(f"all rows in {time.perf_counter() - t0:.0f} s, {ex.workers} {ex.name} workers")
    for g in modes:
        print_table(tables[g], names, tasks, args.trials, seeds, g, PAPER_TABLE if args.world == "libero" else {})
    if args.json:
        from common import about, record, write_json

        keep = ("success_rate", "subgoal_rate", "mean_steps", "mean_retries", "notes")
        write_json(args.json, record(
            benchmark="success", **{k: v for k, v in about(str(run.path), args.world).items() if k != "policy_seed"},
            run=str(run.path), trials=args.trials, trial_seed=args.seed, policy_seeds=seeds,
            tasks=[{"name": t.name, "horizon": t.horizon} for t in tasks], rows=names,
            paper=PAPER_TABLE if args.world == "libero" else {},
            tables={g: {n: {str(s): {r["name"]: {k: r[k] for k in keep if k in r} for r in per_task}
                            for s, per_task in tables[g][n].items()} for n in names} for g in modes}))


def parse_goals(text: str) -> list[str]:
    """``--goals``: comma-separated modes of GOAL_MODES; SystemExit with one line otherwise."""
    from grounding.config import GOAL_MODES

    modes = list(dict.fromkeys(m.strip() for m in text.split(",") if m.strip()))
    bad = [m for m in modes if m not in GOAL_MODES]
    if bad or not modes:
        raise SystemExit(f"--goals {text!r}: use {' or '.join(GOAL_MODES)} (or both, comma-separated)")
    return modes


def print_table(table: dict, names: list[str], tasks: list, trials: int, seeds: list, goals: str, paper: dict) -> None:
    """One protocol's table: success per task and row, the horizons' averages, subgoal and retry rates."""
    many = len(seeds) > 1
    given = "final goal image only" if goals == "final" else "stages' goal images in order"
    print(f"\nsuccess rate per task, {given} ({trials} trials each" + (", mean over the policy seeds" if many else "")
          + "; 'oracle' = privileged scripted controller"
          + ("; paper: the paper's Table 1, LIBERO, mean over 5 seeds" if paper else "") + "):")
    print(f"{'task':22s}" + "".join(f"{n:>17s}" for n in names) + "".join(f"{'paper ' + p:>20s}" for p in paper))
    for i, task in enumerate(tasks):
        print(f"{task.name:22s}"
              + "".join(f"{np.mean([r[i]['success_rate'] for r in table[n].values()]):>17.2f}" for n in names)
              + "".join(f"{p[task.name]:>20.2f}" if task.name in p else f"{'':>20s}" for p in paper.values()))
    for h in ("short", "long"):
        if any(t.horizon == h for t in tasks):
            print(f"{h + ' average':22s}"
                  + "".join(f"{_spread([_average(r, h) for r in table[n].values()]):>17s}" for n in names)
                  + "".join(f"{paper_average(p, h):>20.2f}" for p in paper.values()))
    if many:
        print("\neach policy seed's averages (short / long):")
        for n in names:
            print(f"  {n:16s} " + "   ".join(f"seed {s}: {_average(r, 'short'):.2f} / {_average(r, 'long'):.2f}"
                                             for s, r in table[n].items()))
    print("subgoal rate (long tasks) and retries per trial (short / long):")
    for n in names:
        rows = [r for per_seed in table[n].values() for r in per_seed]
        print(f"  {n:16s} {_average(rows, 'long', 'subgoal_rate'):.2f}   retries "
              f"{_average(rows, 'short', 'mean_retries'):.1f} / {_average(rows, 'long', 'mean_retries'):.1f}")


if __name__ == "__main__":
    main()
