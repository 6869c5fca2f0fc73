"""The policy recipe judged by its closed-loop success over training seeds, each seed shown.

The success table (success.py) evaluates one trained policy. This benchmark trains the
goal-conditioned policy again with other seeds, on the same play data, symbols, C and R, with the
run's own recipe (its selection by validation rollouts included), and evaluates Vis2Plan-A* with
each of them on the same trials as success.py (the same task seeds, so the run's own policy
reproduces success.py's vis2plan-astar row), and the ``direct`` row (the policy alone, given only
the final goal image) beside it. It prints every seed's per-task success, and the mean, standard
deviation and range over seeds of the short- and long-horizon averages, next to the targets
(short mean >= 0.95; long mean >= 0.80 and every seed >= 0.70).

``--last``: also each seed's last checkpoint where its selection kept an earlier one (training
keeps it beside the policy, ``models/policy-last.pt``): selection against none on the same
trainings, the paired difference over seeds and its standard error printed.

``--recipe SETTINGS``: the seeds are trained with these ``vis2plan train`` settings instead of the
run's own recipe, into the A/B's cache (policy_ab.py's policies/ and evals/, outside the work
tree): a training or a row's trials that an A/B or an earlier call made are reused, so the recipe an
A/B kept costs here only its ``direct`` row.

Otherwise each seed's policy lives in RUN/policy-seeds/seed-S/, a run folder that links to RUN's play data,
symbols, frame cache, C and R and holds only its own policy (made with ``vis2plan train
--what policy --seed S``, its log beside it). A seed already trained there is reused. Seeds train
``--train-workers`` at a time (default ``--workers``), the machine's cores shared among them: on
2 cores one training with both threads ran at about 15 steps/s, two side by side at about 5 each,
so ``--train-workers 1`` is the faster choice there.

    python benchmarks/policy_seeds.py [--run runs/bench-grounding] [--seeds 0,1,2] [--trials 20] [--last]
    python benchmarks/policy_seeds.py --run runs/bench-heldout-27182 --recipe "--steps 16000"
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from executor import make_executor
from grounding.config import GOAL_MODES
from vis2plan.context import RunContext
from vis2plan.selection import LAST_POLICY

from common import DEFAULT_RUN, add_trial_args, parse_seeds, record, seed_runs, trained_run, write_json
from success import evaluate_table, row_settings

#: horizon -> (the mean over seeds at least, every seed at least)
TARGETS = {"short": (0.95, None), "long": (0.80, 0.70)}
#: with the final goal image only (``--goals final``): the planner must find the order, so the long
#: tasks' target is lower and Vis2Plan-A* must beat the policy alone by MARGIN, the paired difference
#: over seeds larger than its standard error
FINAL_TARGETS = {"short": (0.95, None), "long": (0.70, None)}
MARGIN = {"long": 0.30}
RECIPE_ROW, BASELINE_ROW = "vis2plan-astar", "direct"


def _averages(per_task: list[dict]) -> dict:
    return {h: float(np.mean([r["success_rate"] for r in per_task if r["horizon"] == h] or [np.nan])) for h in TARGETS}


def _label(k) -> str:
    return f"seed {k[0]} {k[1]}"


def _rows(args) -> list[str]:
    extra = [r for r in (args.rows or "").split(",") if r and r != RECIPE_ROW]
    return list(dict.fromkeys([RECIPE_ROW] + ([] if args.no_direct else [BASELINE_ROW]) + extra))


def _run_table(run: Path, seeds: list[int], tasks: list, args) -> dict:
    """(seed, row) -> per-task rows, the seeds trained with the run's own recipe in RUN/policy-seeds/."""
    dirs = seed_runs(run, seeds, args.train_workers or args.workers or 2, args.ray)
    # success.py's own rows, on its trial seeds (base 0), once per policy
    rows = {(s, row): row_settings(row, dirs[s], goals=args.goals) for row in _rows(args) for s in seeds}
    last = {s: Path(dirs[s]) / "models" / LAST_POLICY for s in seeds} if args.last else {}
    for s, path in last.items():
        if path.exists():  # else the selection kept the last checkpoint: the same policy as the recipe's
            rows[s, "last"] = (*row_settings(RECIPE_ROW, dirs[s], goals=args.goals), path)
    with make_executor(args.workers, args.ray, local_workers=2) as ex:
        return evaluate_table(rows, tasks, args.trials, ex, _label)


def _cached_table(run: Path, argv: list[str], recipe: dict, seeds: list[int], args) -> dict:
    """(seed, row) -> per-task rows, the seeds trained with ``recipe`` in the A/B's cache (one at a
    time, with all the machine's cores) and their trials read from it where an A/B ran them."""
    from policy_ab import evaluate_cached, policy_code, training

    code = policy_code()
    policies = {s: training(run, recipe, argv, s, os.cpu_count() or 1, code) for s in seeds}
    jobs = {(s, row): (run, row, policies[s]) for row in _rows(args) for s in seeds}
    return evaluate_cached(jobs, args.trials, args.tasks, args.workers, args.ray, _label, args.goals)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=DEFAULT_RUN, help=f"the trained run (default {DEFAULT_RUN}, made if missing)")
    ap.add_argument("--seeds", default="0,1,2", help="comma-separated training seeds of the policy")
    ap.add_argument("--trials", type=int, default=20, help="trials per task (default 20, as success.py)")
    ap.add_argument("--tasks", default="short,long", help="short, long or task names (default short,long)")
    ap.add_argument("--no-direct", action="store_true",
                    help=f"leave out the {BASELINE_ROW} row (the policy alone), which is evaluated beside by default")
    ap.add_argument("--rows", default=None, metavar="ROW,ROW",
                    help="more rows of success.py's table evaluated beside with every seed's policy (say gsr,uvd), "
                         "each shown with Vis2Plan-A*'s paired difference and its standard error")
    ap.add_argument("--last", action="store_true",
                    help="also each seed's last checkpoint where its selection kept an earlier one (selection "
                         "against none, on the same trainings)")
    add_trial_args(ap)
    ap.add_argument("--train-workers", type=int, default=None,
                    help="trainings in parallel, the cores shared among them (default --workers, else 2)")
    ap.add_argument("--goals", choices=GOAL_MODES, default="stages",
                    help="how the tasks' goals are given (default stages: their stages' goal images in order; "
                         "final: the final goal image only, the method finds the order; see vis2plan eval --goals)")
    ap.add_argument("--recipe", default=None, metavar="SETTINGS",
                    help="train the seeds with these vis2plan train settings ('' for the default recipe) into the "
                         "A/B's cache (policy_ab.py's), reusing what an A/B trained and evaluated, instead of the "
                         "run's own recipe in RUN/policy-seeds/")
    ap.add_argument("--json", default=None, metavar="FILE",
                    help="also write the figures as JSON, with the command line, the run, the seeds, the machine "
                         "and the code's commit (benchmarks/render_results.py renders docs/results.md from them)")
    args = ap.parse_args()
    if args.trials < 1:
        ap.error(f"--trials must be at least 1, not {args.trials}")
    if args.recipe is not None and args.last:
        ap.error("--last needs the run's own trainings (RUN/policy-seeds/), not --recipe's cached ones")
    seeds = parse_seeds(args.seeds)
    from success import ROWS

    unknown = [r for r in (args.rows or "").split(",") if r and r not in ROWS]
    if unknown:
        ap.error(f"unknown row {unknown[0]!r}; rows are {', '.join(ROWS)}")
    if args.recipe is not None:
        from policy_ab import parse_recipe

        recipe = parse_recipe(args.recipe, "--recipe")  # bad settings: one line, before any work
    run = trained_run(args.run, policy=args.recipe is None)  # --recipe's seeds need no policy of the run's own
    ctx = RunContext(run.path)
    tasks = ctx.tasks(args.tasks)
    if args.recipe is not None:
        table = _cached_table(run.path, *recipe, seeds, args)
    else:
        table = _run_table(run.path, seeds, tasks, args)
    same = [s for s in seeds if args.last and (s, "last") not in table]
    for s in same:
        table[s, "last"] = table[s, RECIPE_ROW]
    avg = {k: _averages(v) for k, v in table.items()}

    if args.recipe is not None:
        print(f"\nrecipe: {args.recipe or '(the default recipe)'}")
    given = ", final goal images only" if args.goals == "final" else ""
    print(f"\nVis2Plan-A* success per task and policy training seed ({args.trials} trials each, the same trials"
          f"{given}):")
    print(f"{'task':22s}" + "".join(f"{'seed ' + str(s):>9s}" for s in seeds) + f"{'mean':>9s}")
    for i, task in enumerate(tasks):
        vals = [table[s, RECIPE_ROW][i]["success_rate"] for s in seeds]
        print(f"{task.name:22s}" + "".join(f"{v:>9.2f}" for v in vals) + f"{np.mean(vals):>9.2f}")
    targets = FINAL_TARGETS if args.goals == "final" else TARGETS
    for h, (target, each) in targets.items():
        if not any(t.horizon == h for t in tasks):
            continue
        avgs = np.array([avg[s, RECIPE_ROW][h] for s in seeds])
        print(f"{h + ' average':22s}" + "".join(f"{v:>9.2f}" for v in avgs) + f"{avgs.mean():>9.2f}")
        sd = avgs.std(ddof=1) if len(avgs) > 1 else float("nan")
        met = avgs.mean() >= target and (each is None or avgs.min() >= each)
        print(f"  {h}: mean {avgs.mean():.3f}, sd over seeds {sd:.3f}, range {avgs.min():.2f}-{avgs.max():.2f}; "
              f"target mean >= {target:.2f}" + (f", every seed >= {each:.2f}" if each is not None else "")
              + f": {'met' if met else 'not met'}")
        others = _rows(args)[1:] + (["last"] if args.last else [])
        for row in others:
            vals = np.array([avg[s, row][h] for s in seeds])
            line = (f"  {row + ' row' if row != 'last' else 'last checkpoint'} on the same seeds: "
                    + " ".join(f"{v:.2f}" for v in vals) + f", mean {vals.mean():.3f}")
            if len(seeds) > 1:  # paired over seeds: the same trials, the same policy
                d = avgs - vals
                line += (f"; {'recipe - last' if row == 'last' else RECIPE_ROW + ' - ' + row} {d.mean():+.3f} "
                         f"(standard error {d.std(ddof=1) / np.sqrt(len(d)):.3f})")
            if row == BASELINE_ROW and args.goals == "final" and h in MARGIN and len(seeds) > 1:
                d = avgs - vals
                se = d.std(ddof=1) / np.sqrt(len(d))
                ok = d.mean() >= MARGIN[h] and d.mean() > se
                line += f"; target {RECIPE_ROW} - {row} >= {MARGIN[h]:.2f}, above its standard error: " \
                        f"{'met' if ok else 'not met'}"
            if row == "last" and same:
                line += f" (seed {', '.join(map(str, same))}: selection kept the last, the same policy)"
            print(line)
    play = ctx.run.config().get("benchmark", {})
    write_json(args.json, record(
        benchmark="policy_seeds", run=str(args.run), play_seed=play.get("play_seed"), episodes=play.get("play_episodes"),
        recipe=args.recipe, goals=args.goals, seeds=seeds, trials=args.trials, tasks=[t.name for t in tasks], targets=targets,
        margin=MARGIN if args.goals == "final" else None,
        rows={row: {str(s): {"per_task": {r["name"]: r["success_rate"] for r in table[s, row]}, **avg[s, row]}
                    for s in seeds} for row in dict.fromkeys(r for _, r in table)}))


if __name__ == "__main__":
    main()
