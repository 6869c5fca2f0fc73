"""The paper's plan-quality table: Vis2Plan, GSR and UVD-graph in one run (target: Vis2Plan 1.00
on both rates).

For short goals (one object changes) and long goals (two or more) from held-out start frames
(keyframes of the episodes the networks never trained on; their frames are also kept out of every
method's memory), it prints
  * R-feasible: the rate of plans whose consecutive subgoals, from the start image on, all satisfy
    R >= delta (delta = min R over positive training pairs);
  * consistent: the rate of plans that are physically consistent by ground truth: after merging
    repeats, consecutive chosen frames differ by the change of one sub-skill (one object's state),
    and the last one shows the goal;
  * found: the rate of queries with a plan at all.

    python benchmarks/plan_quality.py [--run runs/bench-grounding] [--queries 40]
"""

from __future__ import annotations

import argparse

import numpy as np

from grounding import Grounder, downsample, gsr_graph, uvd_graph
from planners import GraphIndex
from sim import PlayData

from common import DEFAULT_RUN, held_out_setup, node_ground_truth, queries, trained_run


def consistent(gts: list[tuple], goal_gt: tuple) -> bool:
    seq = [gts[0]]
    for g in gts[1:]:
        if g != seq[-1]:
            seq.append(g)
    steps_ok = all(sum(x != y for x, y in zip(a, b)) == 1 for a, b in zip(seq, seq[1:]))
    return steps_ok and seq[-1] == goal_gt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=DEFAULT_RUN)
    ap.add_argument("--queries", type=int, default=40, help="queries per horizon")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    run = trained_run(args.run)
    graph, models, held_out, store = held_out_setup(run)
    with PlayData(run.play_path()) as play:
        index = GraphIndex(graph)
        node_gt = node_ground_truth(graph, play)
        qs = queries(graph, index, held_out, args.queries, args.seed)
        from grounding.data import keyframe_occlusion

        grounder = Grounder(graph, store, models, exclude_episodes=held_out, occlusion=keyframe_occlusion(play, graph))
        gsr = gsr_graph(store, models, exclude=held_out)
        uvd = uvd_graph(store, models, exclude=held_out)
        rng = np.random.default_rng(args.seed)
        pool = {n.id: [k for k in graph.keyframes if k.node == n.id and k.episode not in held_out] for n in graph.nodes}
        delta = models.delta
        print(f"{len(held_out)} held-out episodes; delta = {delta:.3f}; GSR graph {len(gsr.frames)} frames, "
              f"UVD graph {len(uvd.frames)} subgoal frames")
        dq = models.delta_quantile
        print(f"R-feasible uses delta = min R over positives ({delta:.3f}); R-feas.q05 the stricter 5% quantile "
              f"({dq:.3f})")
        print(f"{'method':10s} {'horizon':7s} {'queries':>7s} {'found':>6s} {'R-feasible':>10s} {'R-feas.q05':>10s} "
              f"{'consistent':>10s} {'subgoals':>8s}")
        for horizon in ("short", "long"):
            stats = {m: [] for m in ("vis2plan", "gsr", "uvd")}
            for kf, goal_node in qs[horizon]:
                image = play.image(kf.episode, kf.t)
                start_gt = tuple(play.ground_truth(kf.episode).object_states[kf.t])
                goal = graph.node(goal_node).state
                vp = grounder.plan(image, goal, current_node=kf.node)
                frames = [(s.episode, s.t) for s in vp.subgoals]
                rs = [s.reachability for s in vp.subgoals]
                stats["vis2plan"].append((True, all(r >= delta for r in rs), all(r >= dq for r in rs), frames))
                k = pool[goal_node][int(rng.integers(len(pool[goal_node])))]
                goal48 = store.images[store.index(k.episode, k.t)]
                for name, fg in (("gsr", gsr), ("uvd", uvd)):
                    fp = fg.plan(downsample(image, store.size), goal48)
                    fr = [(s.episode, s.t) for s in fp.subgoals]
                    stats[name].append((fp.found, fp.found and all(s.reachability >= delta for s in fp.subgoals),
                                        fp.found and all(s.reachability >= dq for s in fp.subgoals), fr))
                for name in stats:
                    found, feas, feas_q, fr = stats[name][-1]
                    gts = [start_gt] + [tuple(play.ground_truth(e).object_states[t]) for e, t in fr]
                    stats[name][-1] = (found, feas, feas_q, found and consistent(gts, node_gt[goal_node]), len(fr))
            for name, rows in stats.items():
                a = np.array([r[:4] for r in rows], float)
                print(f"{name:10s} {horizon:7s} {len(rows):7d} {a[:, 0].mean():6.2f} {a[:, 1].mean():10.2f} "
                      f"{a[:, 2].mean():10.2f} {a[:, 3].mean():10.2f} {np.mean([r[4] for r in rows]):8.1f}")


if __name__ == "__main__":
    main()
