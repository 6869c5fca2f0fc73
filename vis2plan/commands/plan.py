"""``vis2plan plan``."""

from __future__ import annotations

import sys

from vis2plan.commands.common import planner_help, timeout


def add_parser(sub) -> None:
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
    p.add_argument("--planner", default="astar", help=f"symbolic planner (default astar): {planner_help()}")
    p.add_argument("--method", choices=["vis2plan", "gsr", "uvd"], default="vis2plan", help="default vis2plan")
    p.add_argument("--timeout", type=timeout, default=60.0,
                   help="seconds a PDDL planner may take per symbolic query (default 60)")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.add_argument("--out", metavar="DIR", help="where plan_<method>.json / .png go (default RUN/plans)")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.context import RunContext

    ctx = RunContext(args.run)  # a missing run is said before the heavy imports

    import json as _json
    import re
    from pathlib import Path

    from grounding import downsample, gsr_graph, strip_png, uvd_graph
    from grounding.baselines import frame_plan_dict, goal_frame
    from pddl_out import GoalError, read_image
    from planners import check_planner
    from vis2plan.rundir import atomic_write, plan_files

    check_planner(args.planner)
    res, graph, play = ctx.resolver, ctx.graph, ctx.play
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
    models, store = ctx.models, ctx.frame_store()
    if args.method == "vis2plan":
        solve_path = ctx.solve_path(args.planner, args.timeout, strict=True)
        vp = ctx.grounder().plan(image, goal, current.id if current else None, solve_path)
        out = vp.to_dict(graph, ctx.aliases)
        subgoals, delta, time_s = vp.subgoals, vp.delta, vp.time_s
    else:
        goal_img = read_image(args.goal_image) if args.goal_image else goal_frame(ctx.grounder(), image, play, goal)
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

        out = frame_plan_dict(fp, delta, node_at)
    out["method"] = args.method
    out["from"] = args.start
    out["goal"] = res.describe(goal)
    dest = Path(args.out) if args.out else ctx.run.plans
    frames = [play.image(s.episode, s.t) for s in subgoals]
    caps = [f"{s.episode}:{s.t}\nR={s.reachability:.2f}" for s in subgoals]
    json_path, png_path = plan_files(dest, args.method)
    atomic_write(png_path, strip_png(image, frames, caps, f"{args.method}: {res.describe(goal)}"))
    atomic_write(json_path, _json.dumps(out, indent=1))
    if args.json:
        print(_json.dumps(out, indent=1))
    else:
        print(f"{args.method}: {len(subgoals)} subgoals in {time_s * 1e3:.2f} ms (delta {delta:.3f})")
        for i, s in enumerate(subgoals, 1):
            node = out["subgoals"][i - 1]["node"]
            print(f"  {i:>2}. {s.episode}:{s.t}  node {node}  R={s.reachability:.3f}")
        print(f"wrote {json_path} and {png_path.name}")
    return 0
