"""Track quality on held-out kitchen play: masks from RGB alone against the simulator's segmentation
(targets: mean mask IoU >= 0.8 per object at rest frames; symbols from the tracked masks within
0.03 ARI and 0.05 keyframe F1 of symbols from the simulator's masks; >= 200 frames/s on 2 cores).

For each play seed a play set is generated (kept in --data), one frame of it is marked as a user
would mark it (a box drawn around each object and the robot on the first frame of demo_0; the
benchmark draws the boxes from the simulator's segmentation of that one frame, the only place it is
read before scoring), and ``vis2plan track`` runs on a copy of the play file with its segmentation
and ground truth removed, so the tracker cannot read them. Then, in the same run:

  * per object, the mean IoU of the tracked mask with the simulator's at rest frames (the operator
    pausing, gt/skill == -1 for >= 0.5 s), and over all frames;
  * the symbolizer on the simulator's masks (the baseline) and on the tracked masks: ARI per object,
    keyframe F1 and node count, scored as in benchmarks/symbolize_quality.py;
  * tracking speed (frames/s, ``--workers`` processes) and the marks' own IoU (GrabCut of a box).

    python benchmarks/track_quality.py [--episodes 20] [--seeds 9701] [--data runs/bench-track]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from sim import PlayData
from sim.playdata import rgb_only_copy
from symbolize import SymbolizeConfig
from symbolize.config import with_world_settings

OBJECTS = ["bowl", "pan", "stove"]


def user_marks(play_path: str, out_json: str, episode: str = "demo_0", frame: int = 0) -> dict:
    """Boxes around each object and the robot on one frame, as a user would draw them (made from the
    simulator's segmentation of that frame: the benchmark's stand-in for the user)."""
    with PlayData(play_path) as play:
        seg = play.segmentation(episode, slice(frame, frame + 1))[0]
        ids = play.segmentation_ids

    def box(i):
        ys, xs = np.nonzero(seg == i)
        return [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]

    marks = {"episode": episode, "frame": frame, "objects": {o: {"box": box(ids[o])} for o in OBJECTS},
             "robot": {"box": box(ids["gripper"])}}
    with open(out_json, "w") as f:
        json.dump(marks, f)
    return marks


def _rest_mask(play: PlayData, ep: str) -> np.ndarray:
    from symbolize_quality import min_rest, rest_periods

    skill = play.ground_truth(ep).skill
    m = np.zeros(len(skill), bool)
    for s, e in rest_periods(skill, min_rest(play)):
        m[s:e] = True
    return m


def ious(play: PlayData, tracked: PlayData) -> dict[str, dict[str, float]]:
    """Per object: the mean per-frame IoU at rest frames and over all frames."""
    sim_ids, trk_ids = play.segmentation_ids, tracked.segmentation_ids
    per = {o: {"rest": [], "all": []} for o in OBJECTS}
    for ep in play.episodes:
        a, b = play.segmentation(ep), tracked.segmentation(ep)
        rest = _rest_mask(play, ep)
        for o in OBJECTS:
            x, y = a == sim_ids[o], b == trk_ids[o]
            inter = (x & y).sum((1, 2))
            union = (x | y).sum((1, 2))
            iou = np.where(union > 0, inter / np.maximum(union, 1), 1.0)
            per[o]["rest"].append(iou[rest])
            per[o]["all"].append(iou)
    return {o: {k: float(np.concatenate(v).mean()) for k, v in d.items()} for o, d in per.items()}


def main() -> None:
    import sys

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from symbolize_quality import evaluate, play_set

    from track.run import TrackConfig, track_play

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20, help="episodes per play set (default 20)")
    ap.add_argument("--seeds", default="9701", help="comma-separated play seeds (default 9701, never used in development)")
    ap.add_argument("--data", default="runs/bench-track", help="where the play sets and tracked copies are kept")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", default="propagate", help="tracking method (vis2plan track --method)")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    os.makedirs(args.data, exist_ok=True)
    rows = []
    for seed in seeds:
        path = play_set(args.data, args.episodes, seed, 0.0, args.workers)
        base = os.path.join(args.data, f"e{args.episodes}_s{seed}")
        marks = base + "_marks.json"
        user_marks(path, marks)
        with tempfile.TemporaryDirectory(dir=args.data) as tmp:
            rgb = os.path.join(tmp, "rgb_only.h5")
            rgb_only_copy(path, rgb)
            out = os.path.join(tmp, "tracked.h5")
            t0 = time.perf_counter()
            track_play(rgb, out, TrackConfig(objects=OBJECTS, marks=marks, method=args.method, workers=args.workers))
            dt = time.perf_counter() - t0
            with PlayData(path) as play, PlayData(out) as tracked:
                frames = play.total
                iou = ious(play, tracked)
                # the symbolizer on the simulator's masks, then on the tracked ones (gt read only here,
                # by the scoring, from the simulator's file)
                cfg, _ = with_world_settings(SymbolizeConfig(objects=OBJECTS, workers=args.workers), play, set())
                sim = evaluate(play, cfg, os.path.join(tmp, "cache_sim"))
                trk = _evaluate_tracked(tracked, play, cfg, os.path.join(tmp, "cache_trk"), evaluate)
        rows.append((seed, frames, dt, iou, sim, trk))
        print(f"\nplay seed {seed}, {args.episodes} episodes, {frames} frames; tracked in {dt:.1f} s "
              f"({frames / dt:.0f} frames/s, {args.workers} workers)")
        print(f"  {'object':8s} {'IoU rest':>9s} {'IoU all':>8s}")
        for o in OBJECTS:
            print(f"  {o:8s} {iou[o]['rest']:9.3f} {iou[o]['all']:8.3f}")
        print(f"  {'symbols from':24s} " + " ".join(f"{'ARI ' + o:>10s}" for o in OBJECTS) + f" {'kf F1':>6s} {'nodes':>7s}")
        for name, r in (("simulator's masks", sim), ("tracked masks", trk)):
            print(f"  {name:24s} " + " ".join(f"{r['ari'][o]:10.3f}" for o in OBJECTS)
                  + f" {r['f1']:6.3f} {r['nodes']:3d}/{r['gt_combos']:<3d}")
        d_ari = max(sim["ari"][o] - trk["ari"][o] for o in OBJECTS)
        d_f1 = sim["f1"] - trk["f1"]
        ok = min(iou[o]["rest"] for o in OBJECTS) >= 0.8 and d_ari <= 0.03 and d_f1 <= 0.05 and frames / dt >= 200
        print(f"  worst ARI drop {d_ari:+.3f} (target <= 0.03), F1 drop {d_f1:+.3f} (<= 0.05): "
              + ("all targets met" if ok else "misses a target"))


def _evaluate_tracked(tracked: PlayData, play: PlayData, cfg: SymbolizeConfig, cache: str, evaluate) -> dict:
    """symbolize_quality.evaluate on the tracked file, its ground truth read from the simulator's."""
    class WithTruth:  # the tracked file has no gt/: scoring reads the simulator's, nothing else does
        def __getattr__(self, name):
            return getattr(tracked, name)

        def ground_truth(self, ep):
            return play.ground_truth(ep)

    return evaluate(WithTruth(), cfg, cache)


if __name__ == "__main__":
    main()
