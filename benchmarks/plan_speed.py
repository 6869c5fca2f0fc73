"""The paper's speed table: median plan-generation time of Vis2Plan, GSR and UVD-graph on short and
long goals, in one run (target: Vis2Plan <= 2 ms median; the paper reports 30-50 ms, GSR up to 15 s).

Vis2Plan's time covers C(O_t), phi of the current image, the symbolic search from C's candidates
and the beam search over precomputed candidate embeddings; the baselines' covers embedding the
current and goal images and the shortest-path search over their precomputed graphs.

    python benchmarks/plan_speed.py [--run runs/bench-grounding] [--queries 40]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from grounding import Grounder, downsample, gsr_graph, uvd_graph
from planners import GraphIndex
from sim import PlayData

from common import DEFAULT_RUN, held_out_setup, queries, trained_run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=DEFAULT_RUN)
    ap.add_argument("--queries", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    torch.set_num_threads(2)
    run = trained_run(args.run)
    graph, models, held_out, store = held_out_setup(run)
    with PlayData(run.play_path()) as play:
        qs = queries(graph, GraphIndex(graph), held_out, args.queries, args.seed)
        t0 = time.perf_counter()
        from grounding.data import keyframe_occlusion

        grounder = Grounder(graph, store, models, exclude_episodes=held_out, occlusion=keyframe_occlusion(play, graph))
        t_v = time.perf_counter() - t0
        t0 = time.perf_counter()
        gsr = gsr_graph(store, models, exclude=held_out)
        t_g = time.perf_counter() - t0
        t0 = time.perf_counter()
        uvd = uvd_graph(store, models, exclude=held_out)
        t_u = time.perf_counter() - t0
        print(f"set-up (once per run): vis2plan {t_v:.2f} s, gsr graph {t_g:.2f} s, uvd graph {t_u:.2f} s")
        rng = np.random.default_rng(args.seed)
        pool = {n.id: [k for k in graph.keyframes if k.node == n.id and k.episode not in held_out] for n in graph.nodes}
        for horizon in ("short", "long"):
            times = {"vis2plan": [], "gsr": [], "uvd": []}
            for kf, goal_node in qs[horizon]:
                image = play.image(kf.episode, kf.t)
                goal = graph.node(goal_node).state
                grounder.plan(image, goal, current_node=kf.node)  # warm
                t0 = time.perf_counter()
                grounder.plan(image, goal, current_node=kf.node)
                times["vis2plan"].append(time.perf_counter() - t0)
                k = pool[goal_node][int(rng.integers(len(pool[goal_node])))]
                goal48 = store.images[store.index(k.episode, k.t)]
                for name, fg in (("gsr", gsr), ("uvd", uvd)):
                    t0 = time.perf_counter()
                    fg.plan(downsample(image, store.size), goal48)
                    times[name].append(time.perf_counter() - t0)
            med = {m: statistics.median(v) for m, v in times.items()}
            print(f"{horizon:5s} goals ({len(qs[horizon])} queries): vis2plan {med['vis2plan'] * 1e3:7.3f} ms "
                  f"(target <= 2 ms) | gsr {med['gsr'] * 1e3:8.2f} ms | uvd {med['uvd'] * 1e3:8.2f} ms | "
                  f"gsr / vis2plan = {med['gsr'] / med['vis2plan']:.1f}x")


if __name__ == "__main__":
    main()
