"""Symbolization quality against the simulator's ground truth, swept over data size and play seed
(targets at every size and seed: ARI >= 0.95 per object, keyframe F1 >= 0.9, node count = distinct
ground-truth state combinations at rest).

For each size and seed a play set is generated (kept in --data, reused by later runs; a seed's
smaller sets are the first episodes of its largest, which is all that is recorded), symbolized
(never touching gt/) and scored:
  * per object, the adjusted Rand index of the state clusters at keyframes vs gt/object_states;
  * keyframe precision / recall / F1 against ground-truth rest periods (maximal runs of
    gt/skill == -1 lasting >= 0.5 s); a keyframe inside one is a hit, each period counts once,
    so a second keyframe in the same period is a false positive;
  * the graph's node count vs the distinct ground-truth combinations seen at rest;
  * feature extraction speed (frames/s, on a cold cache).
Beside it, in the same run: the method keeping repeated keyframes (a stable state seen again, such
as the pause after a missed grasp), the method as it was before rest views and same-state links
(keyframes described by their own views, every keyframe clustered alone, any peak of S_t a
keyframe), the paper's objects-only S_t (``robot_weight=0``) as a baseline, the method without
objects' parts (:mod:`symbolize.parts`: links needing a part in sight, parts clustered beside the
features, keyframes dropped whose views show none of an object's parts or an object by fewer than
12 pixels) and the toolkit's defaults.  Every row starts from the world's own settings, as
``vis2plan symbolize`` does (the kitchen's are a peak prominence of 0.3 and the parts; LIBERO's
the hold rule, support-only surroundings, the parts, a robot still for 0.5 s at its 20 Hz and a
stable state's stillest keyframe), so the last row is the toolkit's prominence of 0.6 without parts.

    python benchmarks/symbolize_quality.py [--sizes 6,12,20,40,120] [--seeds 9001,9002,9003]
                                           [--fumbles 0.25] [--data runs/bench-symbols] [--rows 1,3]
                                           [--json benchmarks/results/symbols-....json]
    .venv-libero/bin/python benchmarks/symbolize_quality.py --world libero   # 40 episodes, seed 9405

In LIBERO (``--world libero``) the ground truth is LIBERO's BDDL predicates and play is recorded at
20 Hz; a rest period is 0.5 s whatever the rate.  Its default is one held-out play set of 40
episodes (seed 9405: 9401-9404 were each measured once as held-out and then used in development;
about 31-36 minutes to generate on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
from sklearn.metrics import adjusted_rand_score

from sim import PlayConfig, PlayData, generate_play
from sim.playdata import copy_play
from symbolize import SymbolizeConfig, symbolize
from symbolize.config import with_world_settings

MIN_REST_S = 0.5  # the shortest rest period (seconds)
#: sizes and seeds swept by default, per world
DEFAULTS = {"kitchen": ([6, 12, 20, 40, 120], [9001, 9002, 9003]), "libero": ([40], [9405])}


def min_rest(play: PlayData) -> int:
    """:data:`MIN_REST_S` in frames at the dataset's control rate."""
    return max(1, int(round(MIN_REST_S * float(play.env_args.get("control_hz", 10)))))


def rest_periods(skill: np.ndarray, min_len: int = 5) -> list[tuple[int, int]]:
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
        periods = rest_periods(play.ground_truth(ep).skill, min_rest(play))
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
        for s, e in rest_periods(gt.skill, min_rest(play)):
            combos.add(tuple(gt.object_states[s]))
    t = symbols.timings
    return {"ari": ari, "states": {o: len(symbols.clusters[o].states) for o in cfg.objects}, **scores,
            "nodes": len(g.nodes), "gt_combos": len(combos), "edges": len(g.edges), "time_s": dt,
            "fps": t["frames"] / max(t["features_s"], 1e-9)}


#: no parts (links and clustering on the views' features alone) and any view, however little of an
#: object it shows: what the LIBERO world asked for before symbolize.parts
NO_PARTS = {"state_parts": False, "min_view_px": 1}
#: the row of the toolkit's own defaults, whatever the world asks for (see :func:`row_settings`)
TOOLKIT = "toolkit defaults (no world settings)"
#: the symbolizer before issue 19: keyframes described by their own (possibly occluded) views,
#: every keyframe clustered alone, any peak of S_t a keyframe, the fewest states within 0.03 of the
#: best silhouette
BEFORE = {"rest_window": 0, "link_states": False, "robot_min_still": 7, "robot_still": 0.0,
          "silhouette_tolerance": 0.03}
#: every row is the world's own settings (as ``vis2plan symbolize`` takes them) with its changes
ROWS = {"vis2plan": {}, "vis2plan, repeated keyframes kept": {"merge_repeats": False},
        "before: keyframe views, no links": BEFORE,
        "baseline: paper's objects-only S_t": {"robot_weight": 0.0},
        "without parts (state_parts, min_view_px off)": NO_PARTS,
        TOOLKIT: {}}


def row_settings(name: str, own: dict) -> dict:
    """The settings row ``name`` gives; the toolkit row sets every setting the world names
    (``own``) back to its default."""
    return {k: getattr(SymbolizeConfig(), k) for k in own} if name == TOOLKIT else ROWS[name]


def _int_list(text: str) -> list[int]:
    try:
        out = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers >= 1, got {text!r}")
    return out


def play_set(folder: str, episodes: int, seed: int, fumbles: float, workers: int, world: str = "kitchen",
             whole: int | None = None) -> str:
    """The play set of (world, episodes, seed, fumbles), generated once into ``folder``.  With
    ``whole`` > ``episodes`` it is the first episodes of the set of ``whole`` (recorded first if it
    is not there): an episode is a pure function of (seed, index), so the file is the same, and a
    sweep over sizes records each seed's largest set alone."""
    from dataclasses import replace

    prefix = "play" if world == "kitchen" else f"play_{world}"
    path = os.path.join(folder, f"{prefix}_e{episodes}_s{seed}" + (f"_f{fumbles:g}" if fumbles else "") + ".h5")
    if not os.path.exists(path) and whole is not None and whole > episodes:
        copy_play(play_set(folder, whole, seed, fumbles, workers, world), path, episodes=episodes)
    if not os.path.exists(path):
        os.makedirs(folder, exist_ok=True)
        cfg = PlayConfig(episodes=episodes, seed=seed, workers=workers, world=world)
        cfg = replace(cfg, operator=replace(cfg.operator, fumble_prob=fumbles))
        t0 = time.perf_counter()
        generate_play(cfg, path)
        print(f"  generated {path} in {time.perf_counter() - t0:.0f} s", flush=True)
    return path


def meets(r: dict) -> bool:
    return min(r["ari"].values()) >= 0.95 and r["f1"] >= 0.9 and r["nodes"] == r["gt_combos"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", choices=sorted(DEFAULTS), default="kitchen", help="the world played in (default kitchen)")
    ap.add_argument("--sizes", type=_int_list, default=None,
                    help="episodes per play set (default " + "; ".join(f"{w}: {','.join(map(str, d[0]))}"
                                                                      for w, d in DEFAULTS.items()) + ")")
    ap.add_argument("--seeds", type=_int_list, default=None,
                    help="play seeds (default " + "; ".join(f"{w}: {','.join(map(str, d[1]))}"
                                                          for w, d in DEFAULTS.items()) + ")")
    ap.add_argument("--fumbles", type=float, default=0.0, help="the operator's fumble rate (vis2plan play --fumbles)")
    ap.add_argument("--data", default="runs/bench-symbols", help="where the play sets are kept")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", metavar="FILE", help="also write every set's figures (rendered by render_results.py)")
    ap.add_argument("--rows", default="all", help=f"comma-separated subset of the methods, by number "
                    f"(1-{len(ROWS)}: " + "; ".join(f"{i + 1} {n}" for i, n in enumerate(ROWS)) + ")")
    args = ap.parse_args()
    args.sizes = args.sizes or DEFAULTS[args.world][0]
    args.seeds = args.seeds or DEFAULTS[args.world][1]
    rows = list(ROWS)
    if args.rows != "all":
        try:
            picked = [int(v) for v in args.rows.split(",")]
            if min(picked) < 1:
                raise IndexError
            rows = [rows[i - 1] for i in picked]
        except (ValueError, IndexError):
            ap.error(f"--rows takes numbers 1-{len(ROWS)}, not {args.rows!r}")
    from sim.world import check_available, symbolize_settings, world_class

    check_available(args.world)
    objects = list(world_class(args.world).task_objects)
    own = symbolize_settings(args.world)  # what `vis2plan symbolize` takes for this world's play
    print(f"{args.world}'s own symbolize settings: {own or 'none (the toolkit defaults)'}")
    results: dict[str, list[dict]] = {name: [] for name in rows}
    print(f"{'episodes':>8s} {'seed':>5s}  {'method':36s} " + " ".join(f"{'ARI ' + o:>9s}" for o in objects)
          + f" {'kf F1':>6s} {'nodes':>9s} {'feat fps':>9s}")
    for n in args.sizes:
        for seed in args.seeds:
            path = play_set(args.data, n, seed, args.fumbles, args.workers, args.world, whole=max(args.sizes))
            with tempfile.TemporaryDirectory() as tmp, PlayData(path) as play:
                for name in rows:  # later rows reuse the first's cached features
                    # the row's own settings as a user's, the rest as `vis2plan symbolize` fills them in
                    changes = row_settings(name, own)
                    cfg, _ = with_world_settings(SymbolizeConfig(objects=objects, workers=args.workers, **changes),
                                                 play, set(changes))
                    r = evaluate(play, cfg, os.path.join(tmp, "cache"))
                    results[name].append({**r, "episodes": n, "seed": seed})
                    fps = f"{r['fps']:9.0f}" if name == rows[0] else f"{'':9s}"
                    print(f"{n:8d} {seed:5d}  {name:36s} " + " ".join(f"{r['ari'][o]:9.3f}" for o in objects)
                          + f" {r['f1']:6.3f} {r['nodes']:4d}/{r['gt_combos']:<4d} {fps}"
                          + ("" if meets(r) else "   <- misses a target"), flush=True)
    total = len(args.sizes) * len(args.seeds)
    print(f"\nover {total} {args.world} play sets (sizes {args.sizes}, seeds {args.seeds}, fumbles {args.fumbles:g}):")
    for name, rs in results.items():
        worst = {o: min(r["ari"][o] for r in rs) for o in objects}
        print(f"  {name:36s} all targets met on {sum(meets(r) for r in rs)}/{total}; worst ARI "
              + ", ".join(f"{o} {v:.3f}" for o, v in worst.items())
              + f"; worst F1 {min(r['f1'] for r in rs):.3f}; nodes = ground truth on "
              f"{sum(r['nodes'] == r['gt_combos'] for r in rs)}/{total}")
    fps = [r["fps"] for r in results[rows[0]]]
    print(f"  feature extraction: {min(fps):.0f}-{max(fps):.0f} frames/s (target >= 2000 on 2 cores)")
    if args.json:
        from common import record, write_json

        write_json(args.json, record(benchmark="symbolize_quality", world=args.world, objects=objects,
                                     sizes=args.sizes, seeds=args.seeds, fumbles=args.fumbles, own_settings=own,
                                     rows={name: [{**r, "meets": meets(r)} for r in rs] for name, rs in results.items()}))


if __name__ == "__main__":
    main()
