"""Run several planners on the same queries and compare them with A* (table, JSON rows, plot)."""

from __future__ import annotations

import io
from typing import Callable

from pddl_out.encoding import encode
from pddl_out.goal import describe
from planners.astar import GraphIndex
from planners.solver import check_planner, solve
from symbolize.graph import SymbolicGraph


def compare(graph: SymbolicGraph, queries: list[tuple[dict[str, str], dict[str, str]]], planners: list[str],
            encodings: list[str], aliases=None, timeout: float = 60.0,
            progress: Callable[[], None] | None = None) -> list[dict]:
    """One row per (query, encoding, planner), with ``same_as_astar``: the plan has A*'s length on
    the same encoding (A* is optimal, so a longer plan is suboptimal), and ``same_path``."""
    for p in planners:
        check_planner(p)
    index = GraphIndex(graph)
    rows = []
    for init, goal in queries:
        for encoding in encodings:
            if encoding == "graph" and index.node_of(init) is None:
                continue  # an unobserved start only exists in the factored encoding
            enc = encode(graph, encoding, init, goal, aliases)
            ref = solve(graph, encoding, init, goal, "astar", aliases, encoded=enc, index=index)
            for planner in planners:
                r = solve(graph, encoding, init, goal, planner, aliases, timeout, encoded=enc, index=index)
                same = (r.solved and ref.solved and r.length == ref.length) or (not r.solved and not ref.solved
                                                                                 and r.status == ref.status)
                rows.append({
                    "planner": planner, "encoding": encoding, "init": describe(init, aliases),
                    "goal": describe(goal, aliases), "status": r.status, "length": r.length,
                    "time_s": round(r.time_s, 6), "valid": r.valid, "same_as_astar": bool(same),
                    "same_path": bool(r.solved and ref.solved and r.states() == ref.states()),
                    "unobserved_steps": sum(not s.observed for s in r.plan), "message": r.message,
                })
                if progress:
                    progress()
    return rows


def summarize(rows: list[dict]) -> list[dict]:
    """Per (planner, encoding), planners first (in the rows' order): queries, solved, valid,
    same_as_astar and the median seconds per query."""
    import statistics

    planners = list(dict.fromkeys(r["planner"] for r in rows))
    encodings = list(dict.fromkeys(r["encoding"] for r in rows))
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in sorted(rows, key=lambda r: (planners.index(r["planner"]), encodings.index(r["encoding"]))):
        groups.setdefault((r["planner"], r["encoding"]), []).append(r)
    return [{"planner": p, "encoding": e, "queries": len(sel),
             "solved": sum(r["status"] == "solved" for r in sel),
             "valid": sum(bool(r["valid"]) for r in sel),
             "same_as_astar": sum(r["same_as_astar"] for r in sel),
             "median_s": statistics.median(r["time_s"] for r in sel)} for (p, e), sel in groups.items()]


def timing_png(rows: list[dict]) -> bytes:
    """Planning time per planner and encoding (log scale), every query a dot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    groups: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        groups.setdefault((r["planner"], r["encoding"]), []).append(max(r["time_s"], 1e-6))
    keys = sorted(groups, key=lambda k: (k[1], np.median(groups[k])))
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(keys) + 2), 4.2))
    rng = np.random.default_rng(0)
    for i, k in enumerate(keys):
        v = np.array(groups[k])
        ax.scatter(i + rng.uniform(-0.18, 0.18, len(v)), v, s=10, alpha=0.6,
                   color="tab:blue" if k[1] == "graph" else "tab:orange")
        ax.hlines(np.median(v), i - 0.3, i + 0.3, color="k", lw=2)
    ax.set_yscale("log")
    ax.set_xticks(range(len(keys)))
    ax.set_xticklabels([f"{p}\n({e})" for p, e in keys], fontsize=8)
    ax.set_ylabel("planning time per query (s, log)")
    ax.set_title("planner comparison: every dot a query, bar = median (blue graph, orange factored encoding)",
                 fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
