"""``vis2plan export``."""

from __future__ import annotations

from vis2plan.commands.common import add_state_args, print_table
from vis2plan.rundir import RunError


def add_parser(sub) -> None:
    p = sub.add_parser(
        "export", help="write the symbolic model as PDDL (domain.pddl, problem.pddl)",
        description="Compile RUN/symbols/graph.json into a PDDL domain and problem that any classical "
                    "planner reads. --encoding graph: one action per observed edge (plans are paths in the "
                    "graph). --encoding factored: one action per observed kind of change, with preconditions "
                    "intersected from the contexts it was seen in; it can reach state combinations the data "
                    "never showed.")
    p.add_argument("run", metavar="RUN")
    add_state_args(p)
    p.add_argument("--encoding", choices=["graph", "factored"], default="graph", help="default graph")
    p.add_argument("--out", metavar="DIR", help="output directory (default RUN/pddl)")
    p.add_argument("--explain", action="store_true", help="print the actions with their evidence")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.context import RunContext

    ctx = RunContext(args.run)  # a missing run is said before the heavy imports

    from pathlib import Path

    from pddl_out import encode, explain_rows
    from vis2plan.rundir import DOMAIN, OPERATORS, PROBLEM, atomic_write

    run, res = ctx.run, ctx.resolver
    goal = res.goal(args.goal, args.goal_image)
    init = res.init(args.init)
    enc = encode(res.graph, args.encoding, init, goal, res.aliases)
    import json as _json

    unobserved = enc.model.unobserved_reachable() if args.encoding == "factored" else []
    files = {DOMAIN: enc.domain_text(), PROBLEM: enc.problem_text(),
             OPERATORS: _json.dumps({"encoding": args.encoding, "rows": explain_rows(enc),
                                            "unobserved": unobserved}, indent=1)}
    if args.out:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise RunError(f"--out {out} is a file, not a directory")
        for name, text in files.items():
            atomic_write(out / name, text)
    else:
        out = run.replace_folder("pddl", files)
    run.update_config("export", {"encoding": args.encoding, "goal": res.describe(goal), "init": res.describe(init)})
    print(f"wrote {out}/{DOMAIN}, {PROBLEM} and {OPERATORS} ({args.encoding} encoding: {len(enc.problem.actions)} actions, "
          f"{len(enc.problem.fluents)} fluents)")
    print(f"  init: {res.describe(init)}")
    print(f"  goal: {res.describe(goal)}")
    if args.encoding == "factored":
        new = unobserved
        print(f"  the factored operators reach {len(new)} state combination(s) the data never showed"
              + (":" if new else ""))
        for s in new[:20]:
            print(f"    {res.describe(s)}")
        if len(new) > 20:
            print(f"    ... and {len(new) - 20} more")
    if args.explain:
        print()
        print_table(explain_rows(enc), ["action", "change", "requires", "transitions", "episodes"])
    return 0
