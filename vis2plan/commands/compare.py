"""``vis2plan compare``."""

from __future__ import annotations

import sys

from vis2plan.commands.common import name_list, planner_list, print_table, timeout
from vis2plan.rundir import RunError


def add_parser(sub) -> None:
    p = sub.add_parser("compare", help="compare planners (and encodings) with A* on many queries",
                       description="Run every planner on every query and compare plan length, time and validity "
                                   "with A*. Queries: each --goal from --init (default: where the data starts); "
                                   "--all-pairs: from every node to every other node; with neither, every node as "
                                   "a goal from the initial state. Writes RUN/plans/compare.json and compare.png.")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--goal", action="append", default=[], help="goal expression (repeatable)")
    p.add_argument("--init", help="initial state for --goal queries (as for solve)")
    p.add_argument("--all-pairs", action="store_true", help="every ordered pair of distinct nodes")
    p.add_argument("--planners", type=planner_list, default=["astar", "fast-downward", "fast-downward-opt", "pyperplan"],
                   help="comma-separated planners (default astar,fast-downward,fast-downward-opt,pyperplan); "
                        "commas inside a cmd:\"...\" template's quotes or brackets do not split")
    p.add_argument("--encodings", type=name_list, default=["graph", "factored"],
                   help="comma-separated encodings (default graph,factored)")
    p.add_argument("--timeout", type=timeout, default=60.0, help="seconds per planner call (default 60)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.context import RunContext

    ctx = RunContext(args.run)  # a missing run is said before the heavy imports


    from tqdm import tqdm

    from pddl_out import ENCODINGS
    from planners import check_planner, compare, summarize, timing_png
    from vis2plan.results import CompareResults
    from vis2plan.rundir import COMPARE_PNG, atomic_write

    for p in args.planners:
        check_planner(p)
    for e in args.encodings:
        if e not in ENCODINGS:
            raise RunError(f"unknown encoding {e!r}; use {' or '.join(ENCODINGS)}")
    run, res = ctx.run, ctx.resolver
    g = res.graph
    if args.all_pairs:
        queries = [(a.state, b.state) for a in g.nodes for b in g.nodes if a.id != b.id]
    elif args.goal:
        init = res.init(args.init)
        queries = [(init, res.from_text(t)) for t in args.goal]
    else:
        init = res.init(args.init)
        queries = [(init, n.state) for n in g.nodes if n.state != init]
    total = len(queries) * len(args.planners) * len(args.encodings)
    with tqdm(total=total, desc="compare", unit="run", file=sys.stderr) as bar:
        rows = compare(g, queries, args.planners, args.encodings, res.aliases, args.timeout, progress=lambda: bar.update(1))
    results = CompareResults(rows)
    run.write_compare(results)
    atomic_write(run.plans / COMPARE_PNG, timing_png(rows))
    if args.json:
        print(results.to_json())
        return 0
    short = [dict(r, goal=r["goal"][:40], init=r["init"][:28], time_ms=f"{r['time_s'] * 1e3:.2f}") for r in rows]
    if len(rows) <= 60:
        print_table(short, ["planner", "encoding", "init", "goal", "status", "length", "time_ms", "valid", "same_as_astar"])
    print("\nsummary (median time per query):")
    summary = [dict(s, median_ms=f"{s['median_s'] * 1e3:.3f}") for s in summarize(rows)]
    print_table(summary, ["planner", "encoding", "queries", "solved", "valid", "same_as_astar", "median_ms"])
    print(f"wrote {run.compare_path} and {COMPARE_PNG}")
    return 0
