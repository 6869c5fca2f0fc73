"""Track quality on held-out play: masks from RGB alone against the simulator's segmentation
(targets: mean mask IoU >= 0.8 per object at rest frames; symbols from the tracked masks within
0.03 ARI and 0.05 keyframe F1 of symbols from the simulator's masks, the same node count;
>= 150 frames/s on 2 cores with the robot rendered).

Two rows: the marks alone (the robot's pixels estimated from its marked box), and the robot's
model with the camera's calibration (``vis2plan world-files``: its mask rendered from the play's
proprioception). ``--world libero`` runs on LIBERO play (run it with .venv-libero).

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

    python benchmarks/track_quality.py [--world kitchen] [--episodes 20] [--seeds 9701] [--data runs/bench-track]
        [--rows marks,robot] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from sim import PlayData
from sim.layout import ROBOT_NAMES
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

    robot = next(k for k in ROBOT_NAMES if k in ids)  # the kitchen's "gripper", LIBERO's "robot"
    marks = {"episode": episode, "frame": frame, "objects": {o: {"box": box(ids[o])} for o in OBJECTS},
             "robot": {"box": box(ids[robot])}}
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


#: the rows: how the robot's pixels are had
ROWS = {"marks": "marks only (the robot estimated)", "robot": "robot model (rendered from proprioception)"}


def robot_files(world: str, folder: str) -> tuple[str, str]:
    """The world's robot model and camera file (``vis2plan world-files``), written into ``folder``."""
    from sim.world import make_world

    w = make_world(world)
    try:
        robot, camera = w.robot_files(os.path.join(folder, f"world-files-{world}"))
    finally:
        w.close()
    return str(robot), str(camera)


def main() -> None:
    import sys

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from symbolize_quality import evaluate, play_set

    from track.run import TrackConfig, track_play

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", choices=("kitchen", "libero"), default="kitchen",
                    help="the world played in (default kitchen; libero needs .venv-libero)")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per play set (default 20)")
    ap.add_argument("--seeds", default="9701", help="comma-separated play seeds (default 9701, never used in development)")
    ap.add_argument("--data", default="runs/bench-track", help="where the play sets and tracked copies are kept")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", default="propagate", help="tracking method (vis2plan track --method)")
    ap.add_argument("--rows", default="marks,robot", help="comma-separated rows: " + "; ".join(f"{k}: {v}" for k, v in ROWS.items()))
    ap.add_argument("--json", metavar="FILE", help="also write every figure as JSON")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    rows_asked = [r.strip() for r in args.rows.split(",") if r.strip()]
    bad = [r for r in rows_asked if r not in ROWS]
    if bad:
        sys.exit(f"track_quality: unknown row {bad[0]!r}; rows are {', '.join(ROWS)}")
    os.makedirs(args.data, exist_ok=True)
    model = robot_files(args.world, args.data) if "robot" in rows_asked else None
    figures = {"world": args.world, "objects": OBJECTS, "episodes": args.episodes, "workers": args.workers,
               "method": args.method, "rows": {r: ROWS[r] for r in rows_asked}, "seeds": {}}
    for seed in seeds:
        path = play_set(args.data, args.episodes, seed, 0.0, args.workers, args.world)
        base = os.path.join(args.data, f"{args.world}_e{args.episodes}_s{seed}")
        marks = base + "_marks.json"
        user_marks(path, marks)
        with tempfile.TemporaryDirectory(dir=args.data) as tmp:
            rgb = os.path.join(tmp, "rgb_only.h5")
            rgb_only_copy(path, rgb)
            with PlayData(path) as play:
                frames = play.total
                cfg, _ = with_world_settings(SymbolizeConfig(objects=OBJECTS, workers=args.workers), play, set())
                # the symbolizer on the simulator's masks (gt read only here, by the scoring)
                sim = evaluate(play, cfg, os.path.join(tmp, "cache_sim"))
            out_rows = {}
            for row in rows_asked:
                out = os.path.join(tmp, f"tracked_{row}.h5")
                extra = dict(robot_model=model[0], camera=model[1]) if row == "robot" else {}
                t0 = time.perf_counter()
                track_play(rgb, out, TrackConfig(objects=OBJECTS, marks=marks, method=args.method, workers=args.workers,
                                                 **extra))
                dt = time.perf_counter() - t0
                with PlayData(path) as play, PlayData(out) as tracked:
                    iou = ious(play, tracked)
                    trk = _evaluate_tracked(tracked, play, cfg, os.path.join(tmp, f"cache_{row}"), evaluate)
                out_rows[row] = {"track_s": dt, "fps": frames / dt, "iou": iou, "symbols": trk}
        figures["seeds"][str(seed)] = {"frames": frames, "simulator": sim,
                                       "rows": {k: {**v, "meets": meets(sim, v)} for k, v in out_rows.items()}}
        _print_seed(args, seed, frames, sim, out_rows)
    if args.json:
        from common import record, write_json

        write_json(args.json, json.loads(json.dumps(record(benchmark="track_quality", **figures), default=float)))
        print(f"wrote {args.json}")


def meets(sim: dict, row: dict) -> bool:
    """The issue's targets: IoU at rest >= 0.8 per object, ARI within 0.03 per object and keyframe F1
    within 0.05 of the simulator's masks, the same node count, >= 150 frames/s."""
    trk = row["symbols"]
    return (min(v["rest"] for v in row["iou"].values()) >= 0.8
            and max(sim["ari"][o] - trk["ari"][o] for o in OBJECTS) <= 0.03
            and sim["f1"] - trk["f1"] <= 0.05 and trk["nodes"] == sim["nodes"] and row["fps"] >= 150)


def _print_seed(args, seed: int, frames: int, sim: dict, rows: dict) -> None:
    print(f"\n{args.world} play seed {seed}, {args.episodes} episodes, {frames} frames ({args.workers} workers)")
    print(f"  {'masks from':44s} {'frames/s':>8s} " + " ".join(f"{'IoU ' + o:>10s}" for o in OBJECTS)
          + " " + " ".join(f"{'ARI ' + o:>10s}" for o in OBJECTS) + f" {'kf F1':>6s} {'nodes':>7s}")
    print(f"  {'the simulator':44s} {'':>8s} " + " ".join(f"{'':>10s}" for _ in OBJECTS) + " "
          + " ".join(f"{sim['ari'][o]:10.3f}" for o in OBJECTS) + f" {sim['f1']:6.3f} {sim['nodes']:3d}/{sim['gt_combos']:<3d}")
    for row, r in rows.items():
        trk = r["symbols"]
        print(f"  {ROWS[row]:44s} {r['fps']:8.0f} " + " ".join(f"{r['iou'][o]['rest']:10.3f}" for o in OBJECTS) + " "
              + " ".join(f"{trk['ari'][o]:10.3f}" for o in OBJECTS) + f" {trk['f1']:6.3f} {trk['nodes']:3d}/{trk['gt_combos']:<3d}"
              + ("  meets every target" if meets(sim, r) else "  misses a target"))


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
