"""``vis2plan eval``."""

from __future__ import annotations

import sys

from vis2plan.commands.common import (
    add_executor_args,
    executor_from_args,
    nonneg_float,
    nonneg_int,
    planner_help,
    positive_int,
    print_table,
    timeout,
)


def add_parser(sub) -> None:
    from grounding.config import DEFAULT_VIEWS, GOAL_MODES, EvalConfig
    from sim.libero.scene import EVAL_SETTINGS as libero

    d = EvalConfig()
    p = sub.add_parser("eval", help="closed-loop success rates on the world's tasks",
                       description="Run the tasks of the world the run's play data were recorded in (the "
                                   "kitchen's are the paper's: short turn_on_stove, bowl_on_shelf, bowl_on_stove, "
                                   "pan_on_stove; long stove_pan_bowl, stove_bowl_pan, bowl_shelf_pan_shelf, "
                                   "bowl_stove_pan_shelf, pan_stove_bowl_shelf) from the task's initial state with "
                                   "seeded perturbations, goals given as goal images. Success is judged by the "
                                   f"simulator's predicates within the world's step budget (the kitchen's {d.budget_short} "
                                   f"short / {d.budget_long} long steps at 10 Hz; LIBERO's {libero['budget_short']} / "
                                   f"{libero['budget_long']} at 20 Hz), subgoals "
                                   "in order (--goals final: the final goal image only, the stages in any order). Settings are recorded as [eval] in RUN/config.toml. "
                                   "--policy oracle is a privileged scripted controller, for diagnosis only.")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--world", default=None, metavar="NAME",
                   help="the world to evaluate in; must be the one RUN's play was recorded in (default: that one)")
    p.add_argument("--tasks", default=d.tasks, help=f"short, long, all or task names, comma-separated (default {d.tasks})")
    p.add_argument("--trials", type=positive_int, default=d.trials, help=f"trials per task (default {d.trials})")
    p.add_argument("--planner", default=d.planner, help=f"symbolic planner (default {d.planner}): {planner_help()}")
    p.add_argument("--timeout", type=timeout, default=d.timeout,
                   help=f"seconds a PDDL planner may take per query (default {d.timeout:g})")
    p.add_argument("--policy", choices=["learned", "oracle"], default=d.controller,
                   help=f"controller (default {d.controller})")
    p.add_argument("--method", choices=["vis2plan", "gsr", "uvd", "direct"], default=d.method,
                   help=f"default {d.method}; direct gives the policy only the final goal image")
    p.add_argument("--goals", choices=GOAL_MODES, default=d.goals,
                   help=f"how a task's goal is given (default {d.goals}): stages, its stages' goal images in order, "
                        "each shown once the last is reached; final, its final goal image only, so the method "
                        "must find the stages' order (the planner plans across them, direct has the policy go "
                        "straight for it); success is the final state by the world's predicates either way")
    p.add_argument("--seed", type=nonneg_int, default=d.seed, help=f"seed of the trials' perturbations (default {d.seed})")
    p.add_argument("--budget-short", type=positive_int, default=None, metavar="STEPS",
                   help=f"steps a short task may take (default: the world's; the kitchen's {d.budget_short})")
    p.add_argument("--budget-long", type=positive_int, default=None, metavar="STEPS",
                   help=f"steps a long task may take (default: the world's; the kitchen's {d.budget_long})")
    p.add_argument("--retry-after", type=nonneg_int, default=None, metavar="STEPS",
                   help="steps without reaching a new labelled state before the learned controller withdraws "
                        f"the hand to near its home pose and tries again (default: the world's; the kitchen's "
                        f"{d.retry_after}, LIBERO's {libero['retry_after']}; 0: never)")
    p.add_argument("--stall-after", type=nonneg_int, default=None, metavar="STEPS",
                   help="withdraw and try again sooner, once the hand has stayed within "
                        f"{d.stall_m * 100:g} cm for STEPS steps without a new labelled state (default: the world's, "
                        f"else {d.stall_after or 'off'}; 0: off)")
    p.add_argument("--carry", type=nonneg_float, default=None, metavar="M",
                   help="a position chunk's targets go on from the last chunk's last target, up to M metres from "
                        "the hand, instead of starting where the (lagging) hand is (default: the world's, else "
                        f"{d.carry_m:g}: off)")
    p.add_argument("--workspace", type=nonneg_float, default=None, metavar="M",
                   help="keep a position chunk's targets inside the box of the play's hand positions grown by M "
                        "metres (the workspace play covered; default unbounded)")
    p.add_argument("--views", type=positive_int, default=d.views, metavar="N",
                   help="the learned policy's chunk is the mean over N views of its images: as they are and "
                        f"N-1 shifted by a few pixels (test-time augmentation; default {DEFAULT_VIEWS}; 1: none)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    add_executor_args(p, 1, "trials run")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.context import RunContext

    ctx = RunContext(args.run)  # a missing run, a wrong world or task is said before the heavy imports
    ctx.check_world(args.world)
    tasks = ctx.tasks(args.tasks)

    import numpy as np
    from tqdm import tqdm

    from planners import check_planner
    from sim import contact_sheet
    from vis2plan.results import EvalResults
    from vis2plan.trials import evaluate_run, prime

    check_planner(args.planner)
    run = ctx.run
    cfg = ctx.eval_config(tasks=args.tasks, trials=args.trials, seed=args.seed, planner=args.planner,
                          method=args.method, controller=args.policy, retry_after=args.retry_after,
                          views=args.views, stall_after=args.stall_after, carry_m=args.carry,
                          workspace_m=args.workspace, timeout=args.timeout, budget_short=args.budget_short,
                          budget_long=args.budget_long, goals=args.goals)
    with executor_from_args(args) as ex:
        if ex.runs_here(len(tasks) * cfg.trials):  # built here: its bars shown, its errors said first
            prime(run.path, cfg, ctx.closed_loop(cfg.method, cfg.controller, cfg.planner, quiet=False, cfg=cfg))
        with tqdm(total=len(tasks) * cfg.trials, desc="eval", unit="trial", file=sys.stderr) as bar:
            res = evaluate_run(run.path, cfg, tasks, ex, progress=lambda t, r: bar.update(1),
                               goal_cache=run.goal_cache)
    run.update_config("eval", cfg)
    label = "oracle (privileged scripted controller)" if args.policy == "oracle" else "learned"
    out = EvalResults(planner=args.planner, policy=label, method=args.method, seed=args.seed,
                      retry_after=cfg.retry_after if args.policy == "learned" else 0,
                      views=cfg.views if args.policy == "learned" else 0, tasks=res["tasks"],
                      world=ctx.world_name, goals=cfg.goals)
    results_path = run.write_eval(out, args.method, args.planner, args.policy, cfg.goals)
    rollouts_path = run.rollouts_of(results_path)
    sheets = [(name, frames) for name, frames in res["rollouts"].items() if frames]
    if sheets:  # one rollout per task: a row of six frames each
        from sim.preview import write_png

        tiles, caps = [], []
        for name, frames in sheets:
            step = max(1, len(frames) // 6)
            pick = frames[::step][:6]
            tiles += pick + [np.full_like(frames[0], 255)] * (6 - len(pick))
            caps += [f"{name} t={(i * step + 1) * cfg.record_every}" for i in range(len(pick))] + [""] * (6 - len(pick))
        write_png(rollouts_path, contact_sheet(tiles, caps, cols=6, scale=1))
    if args.json:
        print(out.to_json())
        return 0
    given = "final goal images only" if cfg.goals == "final" else "the stages' goal images in order"
    print(f"{args.method} with the {label} policy, planner {args.planner}, {args.trials} trials per task, "
          f"{given}:")
    rows = [dict(r, success=f"{r['success_rate']:.2f}", subgoals=f"{r['subgoal_rate']:.2f}") for r in res["tasks"]]
    print_table(rows, ["name", "horizon", "trials", "success", "subgoals"])
    for h, mean in out.horizon_means().items():
        print(f"  {h}-horizon average success: {mean:.2f}")
    print(f"wrote {results_path}" + (f" and {rollouts_path.name}" if sheets else ""))
    return 0
