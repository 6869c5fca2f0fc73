"""The ``vis2plan`` command line: a thin layer over each stage's public entry point.

Every user error (bad argument, missing file, malformed goal, ...) ends the command with one line
on stderr, ``vis2plan <command>: error: <what is wrong>``, and exit status 2; nothing half-written
is left behind.  ``VIS2PLAN_DEBUG=1`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from vis2plan.errors import USER_ERRORS
from vis2plan.rundir import RunError


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are one line that points to --help."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _probability(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number between 0 and 1, got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {v:g}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {v}")
    return v


def _timeout(text: str) -> float:
    from planners.solver import PlannerError, check_timeout

    try:
        return check_timeout(text)
    except PlannerError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _number(text: str) -> float:
    """A finite number (range checks are the configs' own, so library callers get them too)."""
    import math

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _planner_list(text: str) -> list[str]:
    from planners.solver import split_planners

    names = split_planners(text)
    if not names:
        raise argparse.ArgumentTypeError("expected comma-separated planners, e.g. astar,fast-downward")
    return names


def _int_range(text: str) -> tuple[int, int]:
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or lo < 1 or hi < lo:
        raise argparse.ArgumentTypeError(f"expected MIN-MAX with 1 <= MIN <= MAX, got {text!r}")
    return lo, hi


# ----------------------------------------------------------------------------------- play
def _add_play(sub) -> None:
    from sim.operator import OperatorConfig

    p = sub.add_parser(
        "play", help="generate scripted play data (play.h5) in the MuJoCo kitchen",
        description="Record N episodes of a scripted, curious teleoperator in the kitchen: 5 to 15 "
                    "random feasible sub-skills each (stove on/off; bowl to table/stove/shelf; pan to "
                    "table/stove/shelf), with pauses and idle hovering (and, with --fumbles, missed "
                    "tries that are then done again). Writes the robomimic/LIBERO "
                    "layout of DESIGN.md; failed episodes are discarded and drawn again.")
    p.add_argument("--episodes", type=_positive_int, default=40, help="episodes to record (default 40)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="play.h5", help="output HDF5 file (default play.h5)")
    p.add_argument("--workers", type=_positive_int, default=1,
                   help="processes recording episodes in parallel; results do not depend on it (default 1)")
    p.add_argument("--skills", type=_int_range, default=(5, 15), metavar="MIN-MAX",
                   help="sub-skills per episode, drawn uniformly (default 5-15, as in the paper)")
    p.add_argument("--fumbles", type=_probability, default=OperatorConfig.fumble_prob, metavar="P",
                   help="chance that a sub-skill is first fumbled (the hand stops beside the handle, rim "
                        "or lever and shuts on nothing) and then tried again, so that a policy sees how to "
                        f"recover from a missed grasp (default {OperatorConfig.fumble_prob:g}: none)")
    p.add_argument("--preview", metavar="PNG", help="also write a contact sheet of one episode")
    p.add_argument("--preview-episode", type=_nonneg_int, default=0, metavar="K",
                   help="episode shown by --preview (default 0)")
    p.set_defaults(func=cmd_play)


def cmd_play(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from sim import OperatorConfig, PlayConfig, PlayData, PlayDataError, episode_preview, generate_play
    from sim.playdata import check_writable

    check_writable(args.out)
    if args.preview:
        check_writable(args.preview)
        if args.preview_episode >= args.episodes:
            raise PlayDataError(f"--preview-episode {args.preview_episode} is not among the "
                                f"{args.episodes} episodes (0..{args.episodes - 1})")
    lo, hi = args.skills
    cfg = PlayConfig(episodes=args.episodes, seed=args.seed, workers=args.workers,
                     operator=OperatorConfig(min_skills=lo, max_skills=hi, fumble_prob=args.fumbles))
    t0 = time.perf_counter()
    with tqdm(total=cfg.episodes, unit="ep", desc="play", file=sys.stderr) as bar:
        frames = 0

        def progress(done: int, n: int) -> None:
            nonlocal frames
            frames += n
            bar.set_postfix(frames=frames)
            bar.update(1)

        summary = generate_play(cfg, args.out, progress)
    dt = time.perf_counter() - t0
    print(f"wrote {summary['path']}: {summary['episodes']} episodes, {summary['frames']} frames "
          f"in {dt:.1f} s ({summary['frames'] / dt:.0f} frames/s); "
          f"{summary['discarded']} failed attempts discarded")
    if args.preview:
        with PlayData(args.out) as play:
            episode_preview(play, play.episodes[args.preview_episode], args.preview)
        print(f"wrote {args.preview}")
    return 0


# ----------------------------------------------------------------------------------- symbolize
def _add_symbolize(sub) -> None:
    from symbolize.config import SymbolizeConfig

    d = SymbolizeConfig()
    p = sub.add_parser(
        "symbolize", help="find stable states, object states and the symbolic transition graph",
        description="Stage 1 of Vis2Plan on unlabeled play data: object-centric features per frame, "
                    "temporal similarity S_t with Gaussian smoothing and peak picking (keyframes = stable "
                    "states), agglomerative clustering of each object's keyframe features (k by silhouette), "
                    "KNN labels for every frame, and the graph of observed transitions. Writes RUN/config.toml "
                    "and RUN/symbols/ (graph.json, frames.npz, labeler.npz, pictures). Never reads gt/.")
    p.add_argument("play", metavar="PLAY.h5", help="play data in the robomimic/LIBERO layout")
    p.add_argument("--objects", required=True, type=_name_list,
                   help="comma-separated task objects, named as in the dataset's segmentation_ids")
    p.add_argument("--out", required=True, metavar="RUN", help="run directory (created if missing)")
    p.add_argument("--features", default=d.features,
                   help="feature extractor: embedded (default, offline) or siglip2:PATH (local checkpoint)")
    p.add_argument("--workers", type=_positive_int, default=2, help="feature-extraction processes (default 2)")
    p.add_argument("--seed", type=_nonneg_int, default=d.seed, help="random seed recorded with the run")
    g = p.add_argument_group("stable states")
    g.add_argument("--sigma", type=_number, default=d.sigma, help=f"Gaussian smoothing of S_t, frames (default {d.sigma})")
    g.add_argument("--nms-window", type=_positive_int, default=d.nms_window,
                   help=f"minimum frames between keyframes (default {d.nms_window})")
    g.add_argument("--min-prominence", type=_number, default=d.min_prominence,
                   help=f"minimum peak prominence of smoothed S_t (default {d.min_prominence})")
    g.add_argument("--min-width", type=_number, default=d.min_width,
                   help=f"minimum peak width in frames (default {d.min_width})")
    g.add_argument("--robot-weight", type=_number, default=d.robot_weight,
                   help=f"weight of the robot's stillness in S_t; 0 = objects only as in the paper (default {d.robot_weight})")
    g.add_argument("--robot-speed", type=_number, default=d.robot_speed,
                   help=f"robot motion (m/frame) at which its stillness falls to 1/e (default {d.robot_speed})")
    g = p.add_argument_group("object states")
    g.add_argument("--max-states", type=_positive_int, default=d.max_states,
                   help=f"largest number of states tried per object (default {d.max_states})")
    g.add_argument("--min-silhouette", type=_number, default=d.min_silhouette,
                   help=f"below this an object has a single state (default {d.min_silhouette})")
    g.add_argument("--silhouette-tolerance", type=_number, default=d.silhouette_tolerance,
                   help=f"take the fewest states scoring within this of the best silhouette (default {d.silhouette_tolerance})")
    g.add_argument("--min-separation", type=_number, default=d.min_separation,
                   help=f"least distance between two states' mean features, normalized units (default {d.min_separation})")
    g.add_argument("--knn-k", type=_positive_int, default=d.knn_k, help=f"KNN neighbours (default {d.knn_k})")
    p.add_argument("--plot-episodes", type=_nonneg_int, default=d.plot_episodes,
                   help=f"episodes whose similarity curves are drawn (default {d.plot_episodes})")
    p.add_argument("--no-cache", action="store_true", help="recompute features even if RUN/cache has them")
    p.add_argument("--image-key", default="obs/agentview_image",
                   help="dataset key of the RGB frames inside each demo (default obs/agentview_image)")
    p.add_argument("--segmentation-key", default="obs/agentview_segmentation",
                   help="dataset key of the instance segmentation (default obs/agentview_segmentation)")
    p.set_defaults(func=cmd_symbolize)


def _name_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected comma-separated names, e.g. bowl,pan,stove")
    return names


def cmd_symbolize(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from sim import PlayData
    from symbolize import SymbolizeConfig, check_inputs, symbol_pictures, symbolize
    from vis2plan.rundir import RunDir

    cfg = SymbolizeConfig(objects=args.objects, features=args.features, sigma=args.sigma,
                          nms_window=args.nms_window, min_prominence=args.min_prominence,
                          min_width=args.min_width, robot_weight=args.robot_weight, robot_speed=args.robot_speed,
                          max_states=args.max_states, min_silhouette=args.min_silhouette,
                          min_separation=args.min_separation,
                          silhouette_tolerance=args.silhouette_tolerance, knn_k=args.knn_k,
                          seed=args.seed, workers=args.workers, plot_episodes=args.plot_episodes)
    with PlayData(args.play, image_key=args.image_key, segmentation_key=args.segmentation_key) as play:
        check_inputs(play, cfg)  # before anything is created or drawn
        run = RunDir(args.out, create=True)
        run.check_symbols_can_change()  # before the features are computed, not after
        with tqdm(total=len(play.episodes), unit="ep", desc="features", file=sys.stderr) as bar:

            def progress(stage: str, done: int, total: int) -> None:
                bar.set_description(stage)
                bar.update(1)

            symbols = symbolize(play, cfg, None if args.no_cache else run.cache / "features", progress)
        aliases = run.aliases()
        pictures = symbol_pictures(symbols, play, aliases)
        stale = run.save_symbols(symbols, pictures, args.play)
        run.update_config("dataset", {"play": str(Path(args.play).resolve()), "image_key": args.image_key,
                                      "segmentation_key": args.segmentation_key})
    g = symbols.graph
    t = symbols.timings
    print(f"{run.path}: {len(g.keyframes)} keyframes, {len(g.nodes)} nodes, {len(g.edges)} edges "
          f"from {t['frames']} frames ({t['frames'] / max(t['features_s'], 1e-9):.0f} frames/s features)")
    for o, info in g.objects.items():
        sil = "single state" if info.silhouette is None else f"silhouette {info.silhouette:.2f}"
        print(f"  {o}: {len(info.states)} states ({sil})")
    print(f"  wrote {run.symbols}/ graph.json frames.npz labeler.npz and {len(pictures)} pictures")
    if stale:
        print(f"  the symbols changed, so what was made from the old ones is removed: {', '.join(stale)}")
    return 0


def _add_graph(sub) -> None:
    p = sub.add_parser("graph", help="print a run's symbolic graph (nodes and edges)",
                       description="Print the nodes and edges of RUN/symbols/graph.json, with the human "
                                   "names of RUN/symbols/aliases.toml where given (bowl.s2 = \"on_stove\").")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--json", action="store_true", help="print graph.json itself")
    p.set_defaults(func=cmd_graph)


def cmd_graph(args) -> int:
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

    print(f"objects: " + ", ".join(f"{o} [{' '.join(name(o, s) for s in i.states)}]" for o, i in g.objects.items()))
    print(f"{len(g.nodes)} nodes:")
    for n in g.nodes:
        print(f"  {n.id:>4}  x{n.count:<4} " + "  ".join(f"{o}={name(o, s)}" for o, s in n.state.items()))
    print(f"{len(g.edges)} edges:")
    for e in g.edges:
        src, dst = g.node(e.src).state, g.node(e.dst).state
        change = ", ".join(f"{o}: {name(o, src[o])} -> {name(o, dst[o])}" for o in src if src[o] != dst[o])
        print(f"  {e.src:>4} -> {e.dst:<4} x{e.count:<3} in {e.episodes} episodes   {change}")
    return 0


# ----------------------------------------------------------------------------------- export
def _add_state_args(p, goal_required: bool = True) -> None:
    g = p.add_mutually_exclusive_group(required=goal_required)
    g.add_argument("--goal", help='goal expression, e.g. "bowl=s2 & stove=s1" or "bowl is on_stove and stove is on"')
    g.add_argument("--goal-image", metavar="PNG",
                   help="goal as an image of the scene; its states are predicted with the run's labeler "
                        "(masks from X.seg.png beside it, else learned from the play data)")
    p.add_argument("--init", help="initial state: a node (n3), a dataset frame (demo_0:118), an image (PNG) "
                                  "or a full assignment; default: where the data starts")


def _add_export(sub) -> None:
    p = sub.add_parser(
        "export", help="write the symbolic model as PDDL (domain.pddl, problem.pddl)",
        description="Compile RUN/symbols/graph.json into a PDDL domain and problem that any classical "
                    "planner reads. --encoding graph: one action per observed edge (plans are paths in the "
                    "graph). --encoding factored: one action per observed kind of change, with preconditions "
                    "intersected from the contexts it was seen in; it can reach state combinations the data "
                    "never showed.")
    p.add_argument("run", metavar="RUN")
    _add_state_args(p)
    p.add_argument("--encoding", choices=["graph", "factored"], default="graph", help="default graph")
    p.add_argument("--out", metavar="DIR", help="output directory (default RUN/pddl)")
    p.add_argument("--explain", action="store_true", help="print the actions with their evidence")
    p.set_defaults(func=cmd_export)


def _load_resolver(run):
    from pddl_out import StateResolver
    from sim import PlayDataError

    graph = run.graph()
    play = None
    try:
        play = _open_play(run)
    except (RunError, PlayDataError):  # the play data is only needed for images; said when it is
        play = None
    return StateResolver(graph, run.aliases(), run.labeler(), run.frame_labels(), play)


def _print_table(rows: list[dict], columns: list[str]) -> None:
    widths = {c: max(len(c), *(len(str(r[c])) for r in rows)) if rows else len(c) for c in columns}
    print("  ".join(c.ljust(widths[c]) for c in columns))
    for r in rows:
        print("  ".join(str(r[c]).ljust(widths[c]) for c in columns))


def cmd_export(args) -> int:
    from pathlib import Path

    from pddl_out import encode, explain_rows
    from vis2plan.rundir import RunDir, atomic_write

    run = RunDir(args.run)
    res = _load_resolver(run)
    goal = res.goal(args.goal, args.goal_image)
    init = res.init(args.init)
    enc = encode(res.graph, args.encoding, init, goal, res.aliases)
    import json as _json

    unobserved = enc.model.unobserved_reachable() if args.encoding == "factored" else []
    files = {"domain.pddl": enc.domain_text(), "problem.pddl": enc.problem_text(),
             "operators.json": _json.dumps({"encoding": args.encoding, "rows": explain_rows(enc),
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
    print(f"wrote {out}/domain.pddl, problem.pddl and operators.json ({args.encoding} encoding: {len(enc.problem.actions)} actions, "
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
        _print_table(explain_rows(enc), ["action", "change", "requires", "transitions", "episodes"])
    return 0


# ----------------------------------------------------------------------------------- solve / compare
def _planner_help() -> str:
    return ('astar (in-process), fast-downward (LAMA-first), fast-downward-opt (A*, LM-cut), pyperplan, '
            'or cmd:"TEMPLATE" with {domain} {problem} {plan} placeholders')


def _add_solve(sub) -> None:
    p = sub.add_parser("solve", help="plan to a goal with A* or a PDDL planner, and validate the plan",
                       description="Solve RUN's symbolic model from an initial state to a goal with one planner; "
                                   "the plan is replayed on the graph (or factored model) and checked by "
                                   "unified-planning's plan validator. Exit status 1 if there is no valid plan "
                                   "(status unsolvable, timeout, error, or invalid: a plan that fails validation).")
    p.add_argument("run", metavar="RUN")
    _add_state_args(p)
    p.add_argument("--planner", default="astar", help=f"default astar; one of {_planner_help()}")
    p.add_argument("--encoding", choices=["graph", "factored"], default="graph", help="default graph")
    p.add_argument("--timeout", type=_timeout, default=60.0, help="seconds before a planner is stopped (default 60)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_solve)


def cmd_solve(args) -> int:
    import json as _json

    from planners import check_planner, solve
    from vis2plan.rundir import RunDir, atomic_write

    check_planner(args.planner)
    run = RunDir(args.run)
    res = _load_resolver(run)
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


def _add_compare(sub) -> None:
    p = sub.add_parser("compare", help="compare planners (and encodings) with A* on many queries",
                       description="Run every planner on every query and compare plan length, time and validity "
                                   "with A*. Queries: each --goal from --init (default: where the data starts); "
                                   "--all-pairs: from every node to every other node; with neither, every node as "
                                   "a goal from the initial state. Writes RUN/plans/compare.json and compare.png.")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--goal", action="append", default=[], help="goal expression (repeatable)")
    p.add_argument("--init", help="initial state for --goal queries (as for solve)")
    p.add_argument("--all-pairs", action="store_true", help="every ordered pair of distinct nodes")
    p.add_argument("--planners", type=_planner_list, default=["astar", "fast-downward", "fast-downward-opt", "pyperplan"],
                   help="comma-separated planners (default astar,fast-downward,fast-downward-opt,pyperplan); "
                        "commas inside a cmd:\"...\" template's quotes or brackets do not split")
    p.add_argument("--encodings", type=_name_list, default=["graph", "factored"],
                   help="comma-separated encodings (default graph,factored)")
    p.add_argument("--timeout", type=_timeout, default=60.0, help="seconds per planner call (default 60)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    p.set_defaults(func=cmd_compare)


def cmd_compare(args) -> int:
    import json as _json

    from tqdm import tqdm

    from pddl_out import ENCODINGS
    from planners import check_planner, compare, timing_png
    from vis2plan.rundir import RunDir, atomic_write

    for p in args.planners:
        check_planner(p)
    for e in args.encodings:
        if e not in ENCODINGS:
            raise RunError(f"unknown encoding {e!r}; use {' or '.join(ENCODINGS)}")
    run = RunDir(args.run)
    res = _load_resolver(run)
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
    atomic_write(run.plans / "compare.json", _json.dumps({"rows": rows}, indent=1))
    atomic_write(run.plans / "compare.png", timing_png(rows))
    if args.json:
        print(_json.dumps({"rows": rows}, indent=1))
        return 0
    short = [dict(r, goal=r["goal"][:40], init=r["init"][:28], time_ms=f"{r['time_s'] * 1e3:.2f}") for r in rows]
    if len(rows) <= 60:
        _print_table(short, ["planner", "encoding", "init", "goal", "status", "length", "time_ms", "valid", "same_as_astar"])
    import statistics

    print("\nsummary (median time per query):")
    summary = []
    for p in args.planners:
        for e in args.encodings:
            sel = [r for r in rows if r["planner"] == p and r["encoding"] == e]
            if not sel:
                continue
            summary.append({"planner": p, "encoding": e, "queries": len(sel),
                            "solved": sum(r["status"] == "solved" for r in sel),
                            "valid": sum(bool(r["valid"]) for r in sel),
                            "same_as_astar": sum(r["same_as_astar"] for r in sel),
                            "median_ms": f"{statistics.median(r['time_s'] for r in sel) * 1e3:.3f}"})
    _print_table(summary, ["planner", "encoding", "queries", "solved", "valid", "same_as_astar", "median_ms"])
    print(f"wrote {run.plans}/compare.json and compare.png")
    return 0


# ----------------------------------------------------------------------------------- train / plan
MODULES = ("predictor", "reachability", "policy")


def _add_train(sub) -> None:
    from grounding import TrainConfig

    d = TrainConfig()
    p = sub.add_parser("train", help="train the next-state predictor and the reachability network",
                       description="Stage 2: train C(O_t), the next-symbolic-state predictor (cross-entropy on the "
                                   "frames of observed transitions), R(s, g) = phi(s)^T psi(g) (contrastive RL, "
                                   "NCE-binary) and the goal-conditioned policy (hindsight goals, 16-action chunks, "
                                   "a regression head or, with --head flow, flow matching) on RUN's play data and symbols. Reports held-out metrics; writes "
                                   "RUN/models/*.pt, metrics.json and loss_curves.png.")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--what", type=_name_list, default=list(MODULES),
                   help=f"comma-separated modules to train (default {','.join(MODULES)})")
    from grounding.policy import PolicyConfig

    dp = PolicyConfig()
    p.add_argument("--steps", type=_positive_int,
                   help=f"training steps of each module (default predictor {d.predictor_steps}, "
                        f"reachability {d.reach_steps}, policy {dp.steps})")
    p.add_argument("--head", choices=["flow", "regression"], default=dp.head,
                   help=f"the policy's action head (default {dp.head})")
    p.add_argument("--keep-robot-in-goals", action="store_true",
                   help="train the policy on goal images with the robot in them (an ablation; by default "
                        "the robot is painted out of goals, so they show only where the objects should be)")
    p.add_argument("--keypoints", type=_nonneg_int, default=dp.keypoints,
                   help=f"learned keypoints (a spatial softmax) in the policy's image encoders (default "
                        f"{dp.keypoints}: none; 16 grasped the bowl better on short tasks but did worse on long ones)")
    p.add_argument("--batch", type=_positive_int, default=d.batch, help=f"batch size (default {d.batch})")
    p.add_argument("--seed", type=_nonneg_int, default=d.seed, help=f"random seed (default {d.seed})")
    p.add_argument("--threads", type=_positive_int, default=d.threads, help=f"torch threads (default {d.threads})")
    p.set_defaults(func=cmd_train)


def _frame_store(run, play, quiet: bool = False, robot_free: bool = False):
    from tqdm import tqdm

    from grounding import FrameStore
    from grounding.policy import robot_ids

    size = 48
    ids = robot_ids(play.segmentation_ids) if robot_free else None
    desc = "goal scenes (robot painted out)" if robot_free else "frames"
    with tqdm(total=len(play.episodes), desc=desc, unit="ep", file=sys.stderr, disable=quiet) as bar:
        return FrameStore.load(play, size, run.cache, progress=lambda k, n: bar.update(1), robot_ids=ids)


def _open_play(run):
    from sim import PlayData

    path = run.play_path()
    if not path.exists():
        raise RunError(f"the run's play data {path} is missing (moved or deleted?)")
    keys = run.config().get("dataset", {})
    return PlayData(path, image_key=keys.get("image_key", "obs/agentview_image"),
                    segmentation_key=keys.get("segmentation_key", "obs/agentview_segmentation"))


def _grounder(graph, store, models, play):
    from grounding import Grounder
    from grounding.data import keyframe_occlusion

    return Grounder(graph, store, models, occlusion=keyframe_occlusion(play, graph))


def cmd_train(args) -> int:
    import json as _json
    from dataclasses import replace

    from tqdm import tqdm

    from grounding import TrainConfig, loss_curves_png, save_bytes, train_predictor, train_reachability
    from vis2plan.rundir import RunDir, atomic_write

    unknown = [w for w in args.what if w not in MODULES]
    if unknown:
        raise RunError(f"unknown module {unknown[0]!r} for --what; modules are {', '.join(MODULES)}")
    run = RunDir(args.run)
    graph = run.graph()
    play = _open_play(run)
    cfg = TrainConfig(batch=args.batch, seed=args.seed, threads=args.threads)
    if args.steps:
        cfg = replace(cfg, predictor_steps=args.steps, reach_steps=args.steps)
    store = _frame_store(run, play)
    metrics_path = run.models / "metrics.json"
    metrics = _json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    curves = {}
    from grounding.policy import PolicyConfig, PolicyData, policy_bytes, train_policy

    pcfg = PolicyConfig(batch=128, seed=args.seed, threads=args.threads, head=args.head,
                        objects=list(graph.objects), image_size=store.size,
                        robot_free_goals=not args.keep_robot_in_goals, keypoints=args.keypoints)
    if args.steps:
        pcfg = replace(pcfg, steps=args.steps)
    for what in args.what:
        total = {"predictor": cfg.predictor_steps, "reachability": cfg.reach_steps, "policy": pcfg.steps}[what]
        with tqdm(total=total, desc=what, unit="step", file=sys.stderr) as bar:
            def progress(name, step, n, loss):
                bar.update(step - bar.n)
                bar.set_postfix(loss=f"{loss:.4f}")

            if what == "predictor":
                tr = train_predictor(store, graph, cfg, progress)
                blob = save_bytes("predictor", tr, cfg, {"node_ids": [n.id for n in graph.nodes]})
            elif what == "reachability":
                tr = train_reachability(store, cfg, progress)
                blob = save_bytes("reachability", tr, cfg)
            else:
                goals = _frame_store(run, play, robot_free=True) if pcfg.robot_free_goals else None
                crop = (pcfg.crop_window, pcfg.crop_size) if pcfg.crop_size else None
                data = PolicyData.load(play, store, pcfg.objects, graph, goal_store=goals, crop=crop)
                tr = train_policy(data, pcfg, progress)
                blob = policy_bytes(tr)
        atomic_write(run.model_path(what), blob)
        metrics[what] = tr.metrics
        curves[what] = tr.losses
        m = tr.metrics
        if what == "policy":
            print(f"policy ({pcfg.head} head): held-out mean absolute error of the executed actions "
                  f"{m.get('val_mae', float('nan')):.3f} (normalized units) ({m['train_s']:.0f} s)")
        elif what == "predictor":
            print(f"predictor: held-out top-1 {m.get('top1', float('nan')):.3f}, top-3 {m.get('top3', float('nan')):.3f} "
                  f"on {m.get('val_frames', 0)} frames of {len(m.get('val_episodes', []))} episodes "
                  f"({m['train_s']:.0f} s)")
        else:
            print(f"reachability: held-out ROC AUC {m.get('val_auc', float('nan')):.3f}; delta = min R over positives "
                  f"{m['delta']:.3f}, {m['delta_q']:.0%} quantile {m['delta_quantile']:.3f} ({m['train_s']:.0f} s)")
    atomic_write(metrics_path, _json.dumps(metrics, indent=1))
    old = {}
    for name in MODULES:
        if name not in curves and run.model_path(name).exists():
            old[name] = run.load_checkpoint(name).get("losses", [])
    atomic_write(run.models / "loss_curves.png", loss_curves_png({**old, **curves}))
    if {"predictor", "reachability"} & set(args.what):  # only what was trained is recorded
        run.update_config("train", cfg)
    if "policy" in args.what:
        run.update_config("train_policy", pcfg)
    print(f"wrote {run.models}/ " + " ".join(f"{w}.pt" for w in args.what) + " metrics.json loss_curves.png")
    return 0


def _add_plan(sub) -> None:
    p = sub.add_parser("plan", help="make a visual plan: dataset images as subgoals from an image to a goal",
                       description="Stage 3: from the current image (a dataset frame EPISODE:T or a PNG) to a goal, "
                                   "plan symbolically from C(O_t)'s candidates and ground every step in a dataset "
                                   "image chosen by beam search on R >= delta (method vis2plan), or with the paper's "
                                   "baselines gsr and uvd. Writes the JSON and a PNG strip to --out (default RUN/plans).")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--from", dest="start", required=True, metavar="EPISODE:T|IMAGE",
                   help="current image: a dataset frame (demo_3:118) or an RGB PNG of the scene")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--goal", help="goal expression, as for solve")
    g.add_argument("--goal-image", metavar="PNG", help="goal image")
    p.add_argument("--planner", default="astar", help=f"symbolic planner (default astar): {_planner_help()}")
    p.add_argument("--method", choices=["vis2plan", "gsr", "uvd"], default="vis2plan", help="default vis2plan")
    p.add_argument("--timeout", type=_timeout, default=60.0,
                   help="seconds a PDDL planner may take per symbolic query (default 60)")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.add_argument("--out", metavar="DIR", help="where plan_<method>.json / .png go (default RUN/plans)")
    p.set_defaults(func=cmd_plan)


def cmd_plan(args) -> int:
    import json as _json
    import re
    from pathlib import Path

    import numpy as np

    from grounding import GroundingError, downsample, gsr_graph, strip_png, uvd_graph
    from pddl_out import GoalError, Names, read_image
    from pddl_out.factored import change_of
    from planners import check_planner, solve
    from vis2plan.rundir import RunDir, atomic_write

    check_planner(args.planner)
    run = RunDir(args.run)
    res = _load_resolver(run)
    graph = res.graph
    models = run.grounding_models()
    play = res.play or _open_play(run)
    m = re.fullmatch(r"(demo_\d+):(\d+)", args.start.strip())
    if m:
        ep, t = m.group(1), int(m.group(2))
        state = res.from_frame(ep, t)
        image = play.image(ep, t)
    else:
        shape = play.images(play.episodes[0], slice(0, 1)).shape[1:]
        image = read_image(args.start, shape)
        state = res.from_image(args.start, image)
    current = graph.node_of(state)
    goal = res.goal(args.goal, args.goal_image)
    store = _frame_store(run, play, quiet=True)
    names = Names(graph, res.aliases)
    if args.method == "vis2plan":
        grounder = _grounder(graph, store, models, play)
        solve_path = None
        if args.planner != "astar":
            def solve_path(node_id, g):
                r = solve(graph, "graph", graph.node(node_id).state, g, args.planner, res.aliases, args.timeout)
                if r.status in ("timeout", "error", "invalid"):  # not "no plan": say what went wrong
                    raise GroundingError(f"planner {args.planner}: {r.status}: {r.message}")
                return [node_id] + [s.node for s in r.plan] if r.solved else None
        vp = grounder.plan(image, goal, current.id if current else None, solve_path)
        out = vp.to_dict(graph)
        prev = current.id if current else None
        for step in out["symbolic"]:
            step["action"] = names.change(change_of(graph, prev, step["node"])) if prev else step["node"]
            prev = step["node"]
        subgoals = vp.subgoals
        delta, time_s = vp.delta, vp.time_s
    else:
        if args.goal_image:
            goal_img = read_image(args.goal_image)
        else:
            nodes = [n.id for n in graph.nodes if all(n.state[o] == s for o, s in goal.items())]
            pool = [k for k in graph.keyframes if k.node in nodes]
            if not pool:
                raise GroundingError(f"no dataset frame shows {res.describe(goal)} to serve as the goal image")
            grounder = _grounder(graph, store, models, play)
            r = [grounder.reachability(image, play.image(k.episode, k.t)) for k in pool]
            k = pool[int(np.argmax(r))]
            goal_img = play.image(k.episode, k.t)
        fg = gsr_graph(store, models) if args.method == "gsr" else uvd_graph(store, models)
        fp = fg.plan(downsample(image, store.size), downsample(goal_img, store.size), max_subgoals=12)
        if not fp.found:
            print(f"vis2plan plan: error: {args.method} found no path to the goal image", file=sys.stderr)
            return 1
        subgoals, delta, time_s = fp.subgoals, models.delta, fp.time_s

        def node_at(ep, t):
            # baseline subgoals are raw frames: one may hide an object (then its node is unknown)
            try:
                n = graph.node_of(res.from_frame(ep, t))
            except GoalError:
                return None
            return n.id if n else None

        out = {"symbolic": [], "subgoals": [{"node": node_at(s.episode, s.t), "episode": s.episode, "t": s.t,
                                              "reachability": round(s.reachability, 4)} for s in subgoals],
               "delta": round(delta, 4), "time_s": round(time_s, 6)}
    out["method"] = args.method
    out["from"] = args.start
    out["goal"] = res.describe(goal)
    dest = Path(args.out) if args.out else run.plans
    frames = [play.image(s.episode, s.t) for s in subgoals]
    caps = [f"{s.episode}:{s.t}\nR={s.reachability:.2f}" for s in subgoals]
    atomic_write(dest / f"plan_{args.method}.png", strip_png(image, frames, caps, f"{args.method}: {res.describe(goal)}"))
    atomic_write(dest / f"plan_{args.method}.json", _json.dumps(out, indent=1))
    if args.json:
        print(_json.dumps(out, indent=1))
    else:
        print(f"{args.method}: {len(subgoals)} subgoals in {time_s * 1e3:.2f} ms (delta {delta:.3f})")
        for i, s in enumerate(subgoals, 1):
            node = out["subgoals"][i - 1]["node"]
            print(f"  {i:>2}. {s.episode}:{s.t}  node {node}  R={s.reachability:.3f}")
        print(f"wrote {dest}/plan_{args.method}.json and .png")
    return 0


# ----------------------------------------------------------------------------------- eval
def _add_eval(sub) -> None:
    from grounding.policy import DEFAULT_VIEWS

    p = sub.add_parser("eval", help="closed-loop success rates on the paper's kitchen tasks",
                       description="Run the paper's tasks (short: turn_on_stove, bowl_on_shelf, bowl_on_stove, "
                                   "pan_on_stove; long: stove_pan_bowl, stove_bowl_pan, bowl_shelf_pan_shelf, "
                                   "bowl_stove_pan_shelf, pan_stove_bowl_shelf) from the paper's initial state with "
                                   "seeded perturbations, goals given as goal images. Success is judged by the "
                                   "simulator's predicates within 400 (short) / 1400 (long) steps, subgoals in order. "
                                   "--policy oracle is a privileged scripted controller, for diagnosis only.")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--tasks", default="short,long", help="short, long, all or task names, comma-separated")
    p.add_argument("--trials", type=_positive_int, default=5, help="trials per task (default 5)")
    p.add_argument("--planner", default="astar", help=f"symbolic planner (default astar): {_planner_help()}")
    p.add_argument("--policy", choices=["learned", "oracle"], default="learned", help="controller (default learned)")
    p.add_argument("--method", choices=["vis2plan", "gsr", "uvd", "direct"], default="vis2plan",
                   help="default vis2plan; direct gives the policy only the final goal image")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="seed of the trials' perturbations (default 0)")
    p.add_argument("--retry-after", type=_nonneg_int, default=None, metavar="STEPS",
                   help="steps without reaching a new labelled state before the learned controller withdraws "
                        "the hand to near its home pose and tries again (default 160; 0: never)")
    p.add_argument("--views", type=_positive_int, default=None, metavar="N",
                   help="the learned policy's chunk is the mean over N views of its images: as they are and "
                        f"N-1 shifted by a few pixels (test-time augmentation; default {DEFAULT_VIEWS}; 1: none)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=cmd_eval)


def build_loop(run, method: str, controller: str, planner: str, quiet: bool = True, retry_after: int | None = None,
               views: int | None = None):
    """A ClosedLoop for ``run`` (used by eval, demo and the success benchmark); ``retry_after`` and
    ``views`` (the policy's test-time augmentation) None keep the defaults."""
    from grounding import gsr_graph, uvd_graph
    from grounding.closed_loop import RETRY_AFTER, ClosedLoop
    from grounding.policy import DEFAULT_VIEWS, Policy
    from planners import solve

    res = _load_resolver(run)
    graph = res.graph
    play = res.play or _open_play(run)
    models = run.grounding_models()
    policy = (Policy(run.load_checkpoint("policy"), views=DEFAULT_VIEWS if views is None else views)
              if controller == "learned" else None)
    store = _frame_store(run, play, quiet=quiet)
    grounder = _grounder(graph, store, models, play)
    solve_path = None
    if planner != "astar":
        cache: dict = {}

        def solve_path(node_id, goal):
            key = (node_id, tuple(sorted(goal.items())))
            if key not in cache:  # plans are cached: a PDDL planner is called once per query
                r = solve(graph, "graph", graph.node(node_id).state, goal, planner, res.aliases)
                cache[key] = [node_id] + [s.node for s in r.plan] if r.solved else None
            return cache[key]
    fg = gsr_graph(store, models) if method == "gsr" else uvd_graph(store, models) if method == "uvd" else None
    return ClosedLoop(graph, res.labeler, grounder, policy, store, play, play.segmentation_ids, method, controller,
                      solve_path, fg, retry_after=RETRY_AFTER if retry_after is None else retry_after)


def cmd_eval(args) -> int:
    import json as _json

    import numpy as np
    from tqdm import tqdm

    from grounding.closed_loop import evaluate
    from planners import check_planner
    from sim import contact_sheet, select_tasks
    from vis2plan.rundir import RunDir, atomic_write

    check_planner(args.planner)
    try:
        tasks = select_tasks(args.tasks)
    except ValueError as e:
        raise RunError(str(e)) from None
    run = RunDir(args.run)
    loop = build_loop(run, args.method, args.policy, args.planner, quiet=False, retry_after=args.retry_after,
                      views=args.views)
    with tqdm(total=len(tasks) * args.trials, desc="eval", unit="trial", file=sys.stderr) as bar:
        res = evaluate(loop, tasks, args.trials, args.seed, progress=lambda t, r: bar.update(1))
    label = "oracle (privileged scripted controller)" if args.policy == "oracle" else "learned"
    out = {"planner": args.planner, "policy": label, "method": args.method, "seed": args.seed,
           "retry_after": loop.retry_after if args.policy == "learned" else 0,
           "views": loop.policy.views if args.policy == "learned" else 0, "tasks": res["tasks"]}
    results_path, rollouts_path = run.eval_results(args.method, args.planner, args.policy)
    atomic_write(results_path, _json.dumps(out, indent=1))
    sheets = [(name, frames) for name, frames in res["rollouts"].items() if frames]
    if sheets:  # one rollout per task: a row of six frames each
        from sim.preview import write_png

        tiles, caps = [], []
        for name, frames in sheets:
            step = max(1, len(frames) // 6)
            pick = frames[::step][:6]
            tiles += pick + [np.full_like(frames[0], 255)] * (6 - len(pick))
            caps += [f"{name} t={(i * step + 1) * 25}" for i in range(len(pick))] + [""] * (6 - len(pick))
        write_png(rollouts_path, contact_sheet(tiles, caps, cols=6, scale=1))
    if args.json:
        print(_json.dumps(out, indent=1))
        return 0
    print(f"{args.method} with the {label} policy, planner {args.planner}, {args.trials} trials per task:")
    rows = [dict(r, success=f"{r['success_rate']:.2f}", subgoals=f"{r['subgoal_rate']:.2f}") for r in res["tasks"]]
    _print_table(rows, ["name", "horizon", "trials", "success", "subgoals"])
    for h in ("short", "long"):
        sel = [r["success_rate"] for r in res["tasks"] if r["horizon"] == h]
        if sel:
            print(f"  {h}-horizon average success: {sum(sel) / len(sel):.2f}")
    print(f"wrote {results_path}" + (f" and {rollouts_path.name}" if sheets else ""))
    return 0


# ----------------------------------------------------------------------------------- demo / report
def _add_demo(sub) -> None:
    p = sub.add_parser("demo", help="run the whole pipeline and write RUN/report.html",
                       description="Generate play data, symbolize, export PDDL, compare A* with the PDDL planners, "
                                   "train the predictor, reachability network and policy, make visual plans for the "
                                   "paper's tasks, evaluate closed loop, and write RUN/report.html. About 15 minutes "
                                   "on 2 cores (--quick: under 5). Stages whose outputs RUN already holds are reused, "
                                   "so a rerun after an interruption continues.")
    p.add_argument("--out", default="runs/demo", metavar="RUN", help="run directory (default runs/demo)")
    p.add_argument("--quick", action="store_true", help="smaller settings: 10 episodes, short training, 1 trial")
    p.add_argument("--episodes", type=_positive_int, help="override the profile's number of episodes")
    p.add_argument("--steps", type=_positive_int, help="override every module's training steps")
    p.add_argument("--trials", type=_positive_int, help="override the trials per task")
    p.add_argument("--seed", type=_nonneg_int, help="seed of the play data and the tasks' scenes")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args) -> int:
    from vis2plan.demo import profile_from, run_demo

    steps = args.steps
    profile = profile_from(args.quick, episodes=args.episodes, trials=args.trials, seed=args.seed,
                           predictor_steps=steps, reach_steps=steps, policy_steps=steps)
    t0 = time.perf_counter()
    report = run_demo(args.out, profile)
    print(f"demo finished in {time.perf_counter() - t0:.0f} s; open {report} in a browser")
    return 0


def _add_report(sub) -> None:
    p = sub.add_parser("report", help="(re)write RUN/report.html from what RUN holds")
    p.add_argument("run", metavar="RUN")
    p.set_defaults(func=cmd_report)


def cmd_report(args) -> int:
    from vis2plan.report import build_report
    from vis2plan.rundir import RunDir

    print(f"wrote {build_report(RunDir(args.run))}")
    return 0


# ----------------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="vis2plan",
        description="Symbolic visual planning from unlabeled robot play data (Vis2Plan): "
                    "play -> symbolize -> export/solve/compare -> train -> plan -> eval, or all of it with demo.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_play(sub)
    _add_symbolize(sub)
    _add_graph(sub)
    _add_export(sub)
    _add_solve(sub)
    _add_compare(sub)
    _add_train(sub)
    _add_plan(sub)
    _add_eval(sub)
    _add_demo(sub)
    _add_report(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, or a bad argument (already reported in one line)
        return int(e.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except USER_ERRORS as e:
        if os.environ.get("VIS2PLAN_DEBUG"):
            raise
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if msg.startswith("error: "):  # never "error: error:"
            msg = msg[len("error: "):]
        if len(msg) > 400:  # a message that echoes huge input stays readable
            msg = msg[:380] + f"... ({len(msg)} characters)"
        print(f"vis2plan {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vis2plan {args.command}: interrupted; finished artifacts are kept, nothing half-written",
              file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
