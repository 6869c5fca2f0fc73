"""``vis2plan solve``."""

from __future__ import annotations

import sys

from vis2plan.commands.common import add_state_args, planner_help, timeout


def add_parser(sub) -> None:
    p = sub.add_parser("solve", help="plan to a goal with A* or a PDDL planner, and validate the plan",
                       description="Solve RUN's symbolic model from an initial state to a goal with one planner; "
                                   "the plan is replayed on the graph (or factored model) and checked by "
                                   "unified-planning's plan validator. Exit status 1 if there is no valid plan "
                                   "(status unsolvable, timeout, error, or invalid: a plan that fails validation).")
    p.add_argument("run", metavar="RUN")
    add_state_args(p)
    p.add_argument("--planner", default="astar", help=f"default astar; one of {planner_help()}")
    p.add_argument("--encoding", choices=["graph", "factored"], default="graph", help="default graph")
    p.add_argument("--timeout", type=timeout, default=60.0, help="seconds before a planner is stopped (default 60)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.context import RunContext

    ctx = RunContext(args.run)  # a missing run is said before the heavy imports

    import json as _json

    from planners import check_planner, solve
    from vis2plan.rundir import atomic_write

    check_planner(args.planner)
    run, res = ctx.run, ctx.resolver
    goal = res.goal(args.goal, args.goal_image)
    init = res.init(args.init)
    r = solve(res.graph, args.encoding, init, goal, args.planner, res.aliases, args.timeout)
    if args.json:
        print(r.to_json())
    else:
        print(f"{r.planner} ({r.encoding} encoding): {r.status}"
              + (f", {r.length} steps in {r.time_s * 1e3:.2f} ms" if r.solved else f" after {r.time_s:.2f} s"))
        print(f"  init: {res.describe(init)}")
        for k, step in enumerate(r.plan, 1):
            mark = "" if step.observed else "   [unobserved]"
            print(f"  {k:>2}. {step.action}  ->  {res.describe(step.state)}{mark}")
        if r.solved:
            print(f"  valid: {r.valid} ({', '.join(r.validated_by)})")
        if r.message and r.solved:
            print(f"  note: {r.message}")
    if not r.solved:
        print(f"vis2plan solve: error: {r.message or r.status}", file=sys.stderr)
        return 1
    atomic_write(run.solve_result(args.planner, args.encoding), _json.dumps(r.to_dict(), indent=1))
    return 0
