"""``vis2plan graph``."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("graph", help="print a run's symbolic graph (nodes and edges)",
                       description="Print the nodes and edges of RUN/symbols/graph.json, with the human "
                                   "names of RUN/symbols/aliases.toml where given (bowl.s2 = \"on_stove\").")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--json", action="store_true", help="print graph.json itself")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.rundir import RunDir

    run = RunDir(args.run)
    g = run.graph()
    if args.json:
        print(g.to_json(), end="")
        return 0
    aliases = run.aliases()

    def name(o, s):
        a = aliases.get(o, {}).get(s)
        return f"{s} ({a})" if a else s

    print("objects: " + ", ".join(f"{o} [{' '.join(name(o, s) for s in i.states)}]" for o, i in g.objects.items()))
    print(f"{len(g.nodes)} nodes:")
    for n in g.nodes:
        print(f"  {n.id:>4}  x{n.count:<4} " + "  ".join(f"{o}={name(o, s)}" for o, s in n.state.items()))
    print(f"{len(g.edges)} edges:")
    for e in g.edges:
        src, dst = g.node(e.src).state, g.node(e.dst).state
        change = ", ".join(f"{o}: {name(o, src[o])} -> {name(o, dst[o])}" for o in src if src[o] != dst[o])
        print(f"  {e.src:>4} -> {e.dst:<4} x{e.count:<3} in {e.episodes} episodes   {change}")
    return 0
