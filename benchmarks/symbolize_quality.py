"""Symbolization quality against the simulator's ground truth (targets: ARI >= 0.95 per object,
keyframe F1 >= 0.9, node count = distinct ground-truth state combinations at rest).

Generates a play set with seeds no test uses, symbolizes it (never touching gt/), then scores:
  * per object, the adjusted Rand index of the state clusters at keyframes vs gt/object_states;
  * keyframe precision / recall / F1 against ground-truth rest periods (maximal runs of
    gt/skill == -1 lasting >= 0.5 s); a keyframe inside one is a hit, each period counts once,
    so a second keyframe in the same period is a false positive;
  * the graph's node count vs the distinct ground-truth combinations seen at rest.
The same is printed for the paper's objects-only S_t (robot_weight = 0) as a baseline.

    python benchmarks/symbolize_quality.py [--episodes 40] [--seed 9001] [--play PATH]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
from sklearn.metrics import adjusted_rand_score

from sim import PlayConfig, PlayData, generate_play
from symbolize import SymbolizeConfig, symbolize

MIN_REST = 5  # frames = 0.5 s at 10 Hz


def rest_periods(skill: np.ndarray, min_len: int = MIN_REST) -> list[tuple[int, int]]:
    """Maximal runs [start, stop) of skill == -1 lasting at least ``min_len`` frames."""
    out, t, T = [], 0, len(skill)
    while t < T:
        if skill[t] == -1:
            s = t
            while t < T and skill[t] == -1:
                t += 1
            if t - s >= min_len:
                out.append((s, t))
        else:
            t += 1
    return out


def keyframe_scores(keyframes_by_episode: dict[str, list[int]], play: PlayData) -> dict[str, float]:
    tp = fp = n_periods = 0
    for ep, kfs in keyframes_by_episode.items():
        periods = rest_periods(play.ground_truth(ep).skill)
        n_periods += len(periods)
        hit: set[int] = set()
        for k in kfs:
            inside = [i for i, (s, e) in enumerate(periods) if s <= k < e]
            if inside and inside[0] not in hit:
                tp += 1
                hit.add(inside[0])
            else:
                fp += 1
    p = tp / max(tp + fp, 1)
    r = tp / max(n_periods, 1)
    return {"precision": p, "recall": r, "f1": 2 * p * r / max(p + r, 1e-12), "keyframes": tp + fp,
            "periods": n_periods}


def evaluate(play: PlayData, cfg: SymbolizeConfig, cache: str) -> dict:
    t0 = time.perf_counter()
    symbols = symbolize(play, cfg, cache_dir=cache)
    dt = time.perf_counter() - t0
    g = symbols.graph
    by_ep: dict[str, list[int]] = {}
    for k in g.keyframes:
        by_ep.setdefault(k.episode, []).append(k.t)
    scores = keyframe_scores({ep: by_ep.get(ep, []) for ep in play.episodes}, play)
    gt_at_kf = np.array([play.ground_truth(k.episode).object_states[k.t] for k in g.keyframes])
    gt_objects = list(play.ground_truth(play.episodes[0]).objects)
    ari = {}
    for o in cfg.objects:
        col = gt_objects.index(o)
        ari[o] = adjusted_rand_score(gt_at_kf[:, col], symbols.clusters[o].labels)
    combos = set()
    for ep in play.episodes:
        gt = play.ground_truth(ep)
        for s, e in rest_periods(gt.skill):
            combos.add(tuple(gt.object_states[s]))
    return {"ari": ari, "states": {o: len(symbols.clusters[o].states) for o in cfg.objects}, **scores,
            "nodes": len(g.nodes), "gt_combos": len(combos), "edges": len(g.edges), "time_s": dt}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=9001)
    ap.add_argument("--play", help="use this play.h5 instead of generating one")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.play or os.path.join(tmp, "play.h5")
        if not args.play:
            t0 = time.perf_counter()
            summary = generate_play(PlayConfig(episodes=args.episodes, seed=args.seed, workers=args.workers), path)
            print(f"generated {summary['episodes']} episodes, {summary['frames']} frames (seed {args.seed}) "
                  f"in {time.perf_counter() - t0:.0f} s")
        with PlayData(path) as play:
            objects = ["bowl", "pan", "stove"]
            rows = [("vis2plan (objects + robot stillness)", SymbolizeConfig(objects=objects, workers=args.workers)),
                    ("baseline: paper's objects-only S_t", SymbolizeConfig(objects=objects, workers=args.workers,
                                                                           robot_weight=0.0))]
            for name, cfg in rows:
                r = evaluate(play, cfg, os.path.join(tmp, "cache"))
                print(f"\n{name}")
                for o in objects:
                    print(f"  ARI {o:6s} {r['ari'][o]:.3f}   ({r['states'][o]} states)   target >= 0.95")
                print(f"  keyframes: precision {r['precision']:.3f}  recall {r['recall']:.3f}  "
                      f"F1 {r['f1']:.3f}   ({r['keyframes']} keyframes, {r['periods']} rest periods)   target >= 0.9")
                print(f"  graph: {r['nodes']} nodes (ground truth: {r['gt_combos']} state combinations at rest), "
                      f"{r['edges']} edges; symbolize took {r['time_s']:.1f} s")


if __name__ == "__main__":
    main()
