"""``vis2plan symbolize``."""

from __future__ import annotations

import argparse
import sys

from vis2plan.commands.common import (
    add_executor_args,
    executor_from_args,
    name_list,
    nonneg_int,
    number,
    positive_int,
    workers_of,
)

#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("out",)


def add_parser(sub) -> None:
    from sim.layout import IMAGE, SEGMENTATION
    from symbolize.config import REPEAT_KEYFRAMES, SymbolizeConfig
    from symbolize.tracks import TRACK_SOURCES

    d = SymbolizeConfig()
    p = sub.add_parser(
        "symbolize", help="find stable states, object states and the symbolic transition graph",
        description="Stage 1 of Vis2Plan on unlabeled play data: object-centric features per frame, "
                    "temporal similarity S_t with Gaussian smoothing and peak picking (keyframes = stable "
                    "states, where the robot is at rest; one per stable state: a keyframe showing every object as "
                    "the one before is dropped), agglomerative clustering of each object's keyframe "
                    "features (read from its least occluded view in the same state; keyframes the images show "
                    "in one state kept together; k by silhouette), "
                    "KNN labels for every frame, and the graph of observed transitions. Writes RUN/config.toml "
                    "and RUN/symbols/ (graph.json, frames.npz, labeler.npz, pictures). Never reads gt/.")
    p.add_argument("play", metavar="PLAY.h5", help="play data in the robomimic/LIBERO layout")
    p.add_argument("--objects", required=True, type=name_list,
                   help="comma-separated task objects, named as in the dataset's segmentation_ids")
    p.add_argument("--out", required=True, metavar="RUN", help="run directory (created if missing)")
    p.add_argument("--features", default=None,
                   help=f"feature extractor: embedded (offline), embedded:support-only (surroundings without "
                        f"other tracked objects but the support) or siglip2:PATH (a local checkpoint); default "
                        f"{d.features}, or what the dataset's world asks for (LIBERO: embedded:support-only)")
    p.add_argument("--tracks", default=d.tracks,
                   help=f"where the objects' masks come from: {', '.join(sorted(TRACK_SOURCES))} (default {d.tracks}: "
                        "the dataset's instance segmentation)")
    add_executor_args(p, 2, "episodes' features extracted")
    p.add_argument("--seed", type=nonneg_int, default=d.seed, help="random seed recorded with the run")
    g = p.add_argument_group("stable states")
    g.add_argument("--sigma", type=number, default=d.sigma, help=f"Gaussian smoothing of S_t, frames (default {d.sigma})")
    g.add_argument("--nms-window", type=positive_int, default=d.nms_window,
                   help=f"minimum frames between keyframes (default {d.nms_window})")
    g.add_argument("--min-prominence", type=number, default=None,
                   help=f"minimum peak prominence of smoothed S_t (default {d.min_prominence}, or what the "
                        f"dataset's world asks for: the kitchen 0.3)")
    g.add_argument("--min-width", type=number, default=d.min_width,
                   help=f"minimum peak width in frames (default {d.min_width})")
    g.add_argument("--robot-weight", type=number, default=d.robot_weight,
                   help=f"weight of the robot's stillness in S_t; 0 = objects only as in the paper (default {d.robot_weight})")
    g.add_argument("--robot-speed", type=number, default=d.robot_speed,
                   help=f"robot motion (m/frame) at which its stillness falls to 1/e (default {d.robot_speed})")
    g.add_argument("--robot-min-still", type=positive_int, default=None,
                   help=f"frames the robot must stay still to count as still (default {d.robot_min_still}: 0.5 s "
                        "at 10 Hz, or what the dataset's world asks for: LIBERO 10, 0.5 s at its 20 Hz)")
    g.add_argument("--robot-still", type=number, default=d.robot_still,
                   help="least robot stillness at a keyframe: a still scene while the hand creeps up on an "
                        f"object is no stable state; 0 keeps every peak (default {d.robot_still})")
    g.add_argument("--hold-rule", action=argparse.BooleanOptionalAction, default=None,
                   help="a hand holding something is no stable state: the robot counts as still only while "
                        "its fingers are not stopped part-way (see --hold-low/--hold-high); off by default, "
                        "on for play of a world that asks for it (LIBERO)")
    g.add_argument("--hold-low", type=number, default=d.hold_low,
                   help="with --hold-rule: fingers stopped between --hold-low and --hold-high of the dataset's "
                        f"closed..open range of widths hold something (default {d.hold_low})")
    g.add_argument("--hold-high", type=number, default=d.hold_high,
                   help=f"see --hold-low (default {d.hold_high})")
    g = p.add_argument_group("object states")
    g.add_argument("--rest-window", type=nonneg_int, default=d.rest_window,
                   help="frames searched either side of a keyframe for each object's least occluded view "
                        f"in the same state; 0 uses the keyframe's own view (default {d.rest_window})")
    g.add_argument("--no-links", action="store_true",
                   help="cluster every keyframe on its features alone, not keeping together the keyframes "
                        "that the images show with an object unmoved and unchanged")
    g.add_argument("--state-parts", action=argparse.BooleanOptionalAction, default=None,
                   help="find the parts of each object that change in place (a knob, a burner) from the "
                        "dataset; a link needs both views to show a quarter of them, keyframes are clustered on "
                        "them beside their features, and a keyframe whose view shows none of them is dropped; "
                        "off by default, on for play of a world that asks for it (LIBERO)")
    g.add_argument("--min-view-px", type=positive_int, default=None,
                   help=f"drop a keyframe whose view of some object shows fewer of its pixels (default "
                        f"{d.min_view_px}, or what the dataset's world asks for: LIBERO 12)")
    g.add_argument("--keep-repeats", action="store_true",
                   help="keep a keyframe that shows every object as the keyframe before it did (by "
                        "default it is that stable state seen again, e.g. a pause after a missed grasp, "
                        "and is dropped)")
    g.add_argument("--repeat-keyframe", choices=REPEAT_KEYFRAMES, default=None,
                   help="the keyframe kept for a stable state seen several times in a row: its first "
                        "(a later stillness in it is the next sub-skill's try, such as the pause after a "
                        f"missed grasp) or its stillest (default {d.repeat_keyframe}, or what the dataset's "
                        "world asks for: LIBERO stillest)")
    g.add_argument("--max-states", type=positive_int, default=d.max_states,
                   help=f"largest number of states tried per object (default {d.max_states})")
    g.add_argument("--min-silhouette", type=number, default=d.min_silhouette,
                   help=f"below this an object has a single state (default {d.min_silhouette})")
    g.add_argument("--silhouette-tolerance", type=number, default=d.silhouette_tolerance,
                   help=f"take the fewest states scoring within this of the best silhouette (default {d.silhouette_tolerance})")
    g.add_argument("--min-separation", type=number, default=d.min_separation,
                   help=f"least distance between two states' mean features, normalized units (default {d.min_separation})")
    g.add_argument("--knn-k", type=positive_int, default=d.knn_k, help=f"KNN neighbours (default {d.knn_k})")
    p.add_argument("--plot-episodes", type=nonneg_int, default=d.plot_episodes,
                   help=f"episodes whose similarity curves are drawn (default {d.plot_episodes})")
    p.add_argument("--no-cache", action="store_true", help="recompute features even if RUN/cache has them")
    p.add_argument("--image-key", default=IMAGE, help=f"dataset key of the RGB frames inside each demo (default {IMAGE})")
    p.add_argument("--segmentation-key", default=SEGMENTATION,
                   help=f"dataset key of the instance segmentation (default {SEGMENTATION})")
    p.set_defaults(func=run)


def _flag(name: str, value) -> str:
    """A setting as the command line gives it."""
    name = name.replace("_", "-")
    return f"--{name}" if value is True else f"--no-{name}" if value is False else f"--{name} {value}"


def run(args) -> int:
    from pathlib import Path

    from sim.playdata import PlayData
    from symbolize.config import SymbolizeConfig, with_world_settings

    # what the command line gave; the rest may come from the dataset's world, once it is read
    given = {k: v for k, v in (("features", args.features), ("hold_rule", args.hold_rule),
                               ("state_parts", args.state_parts), ("min_view_px", args.min_view_px),
                               ("robot_min_still", args.robot_min_still),
                               ("min_prominence", args.min_prominence),
                               ("repeat_keyframe", args.repeat_keyframe)) if v is not None}
    cfg = SymbolizeConfig(objects=args.objects, tracks=args.tracks, sigma=args.sigma,
                          nms_window=args.nms_window,
                          min_width=args.min_width, robot_weight=args.robot_weight, robot_speed=args.robot_speed,
                          robot_still=args.robot_still,
                          hold_low=args.hold_low, hold_high=args.hold_high,
                          rest_window=args.rest_window, link_states=not args.no_links,
                          merge_repeats=not args.keep_repeats,
                          max_states=args.max_states, min_silhouette=args.min_silhouette,
                          min_separation=args.min_separation,
                          silhouette_tolerance=args.silhouette_tolerance, knn_k=args.knn_k,
                          seed=args.seed, workers=workers_of(args), plot_episodes=args.plot_episodes, **given)
    cfg.check()
    with PlayData(args.play, image_key=args.image_key, segmentation_key=args.segmentation_key) as play:
        cfg, taken = with_world_settings(cfg, play, set(given))
        from tqdm import tqdm  # the heavy imports come after the cheap checks

        from symbolize import check_inputs, symbol_pictures, symbolize
        from vis2plan.rundir import RunDir

        check_inputs(play, cfg)  # before anything is created or drawn
        run = RunDir(args.out, create=True)
        run.check_symbols_can_change()  # before the features are computed, not after
        if taken:  # said once the input is known good: a bad input's error stays the only line
            print(f"{cfg.world_settings} play: symbolizing with its world's settings "
                  f"{', '.join(_flag(k, v) for k, v in taken.items())} (give them on the command line to change)",
                  file=sys.stderr)
        with executor_from_args(args) as ex, \
                tqdm(total=len(play.episodes), unit="ep", desc="features", file=sys.stderr) as bar:

            step = ["features"]

            def progress(stage: str, done: int, total: int) -> None:
                if not stage.startswith(step[0]):  # a new stage: the bar starts again
                    step[0] = stage
                    bar.reset(total=total)
                bar.set_description(stage)
                bar.update(1)

            symbols = symbolize(play, cfg, None if args.no_cache else run.cache / "features", progress, ex)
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
