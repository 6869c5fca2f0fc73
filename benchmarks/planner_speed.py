"""Planner speed: A* on the kitchen graph (target <= 50 us per query) and on synthetic graphs of
10^2 to 10^5 nodes (target <= 100 ms at 10^5), and the PDDL planners' medians, in one run, with
the cost of validating every plan (replay + unified-planning's validator) beside each.

The kitchen graph comes from --run RUN, or from a play set generated and symbolized here.

    python benchmarks/planner_speed.py [--run RUN] [--queries 20] [--seed 9201]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

import numpy as np

from pddl_out import encode
from planners import GraphIndex, solve, synthetic_graph


def kitchen_graph(run: str | None, seed: int, tmp: str):
    if run:
        from vis2plan.rundir import RunDir

        return RunDir(run).graph()
    from sim import PlayConfig, PlayData, generate_play
    from symbolize import SymbolizeConfig, symbolize

    path = os.path.join(tmp, "play.h5")
    generate_play(PlayConfig(episodes=16, seed=seed, workers=2), path)
    with PlayData(path) as play:
        return symbolize(play, SymbolizeConfig(objects=["bowl", "pan", "stove"], workers=2)).graph


def time_astar(index: GraphIndex, queries, repeat: int) -> float:
    """Median seconds per query (each query timed ``repeat`` times, best kept)."""
    per = []
    for start, goal in queries:
        best = float("inf")
        for _ in range(repeat):
            t = time.perf_counter()
            index.astar(start, goal)
            best = min(best, time.perf_counter() - t)
        per.append(best)
    return statistics.median(per)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run")
    ap.add_argument("--queries", type=int, default=20, help="queries per PDDL planner and encoding")
    ap.add_argument("--seed", type=int, default=9201)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        g = kitchen_graph(args.run, args.seed, tmp)
    index = GraphIndex(g)
    pairs = [(index.index[a.id], b.state) for a in g.nodes for b in g.nodes if a.id != b.id]
    t = time_astar(index, pairs, 20)
    print(f"kitchen graph: {len(g.nodes)} nodes, {len(g.edges)} edges, {len(pairs)} ordered node pairs")
    print(f"  A* median per query: {t * 1e6:8.1f} us   (target <= 50 us)")

    print("synthetic graphs (3 states per object, single-object edges kept with p = 0.8):")
    rng = np.random.default_rng(args.seed)
    for n in (100, 1_000, 10_000, 100_000):
        sg = synthetic_graph(n, seed=args.seed)
        si = GraphIndex(sg)
        qs = [(int(rng.integers(n)), dict(sg.nodes[int(rng.integers(n))].state)) for _ in range(100)]
        t = time_astar(si, qs, 3)
        print(f"  {n:>7} nodes, {len(sg.edges):>8} edges: A* median {t * 1e3:8.3f} ms"
              + ("   (target <= 100 ms)" if n == 100_000 else ""))

    print(f"PDDL planners on the kitchen graph ({args.queries} queries each, median wall time incl. process start):")
    picks = rng.choice(len(pairs), size=min(args.queries, len(pairs)), replace=False)
    queries = [(g.nodes[pairs[i][0]].state, pairs[i][1]) for i in picks]
    print("  every plan is validated before it is called solved (replay on the graph or factored model, then")
    print("  unified-planning's sequential plan validator); its cost is shown beside the planner's own time")
    for encoding in ("graph", "factored"):
        encs = [encode(g, encoding, a, b) for a, b in queries]
        for planner in ("astar", "pyperplan", "fast-downward", "fast-downward-opt"):
            times, checks, lengths, valid = [], [], [], 0
            for (a, b), enc in zip(queries, encs):
                r = solve(g, encoding, a, b, planner, encoded=enc, index=index, timeout=60)
                times.append(r.time_s)
                checks.append(r.validate_s)
                valid += bool(r.valid)
                lengths.append(r.length or 0)
            plan_ms, check_ms = statistics.median(times) * 1e3, statistics.median(checks) * 1e3
            print(f"  {planner:18s} {encoding:9s} median {plan_ms:9.3f} ms + validation {check_ms:7.3f} ms "
                  f"({check_ms / (plan_ms + check_ms):4.0%} of the total)   valid {valid}/{len(queries)}   "
                  f"mean length {np.mean(lengths):.2f}")


if __name__ == "__main__":
    main()
