"""``vis2plan play``."""

from __future__ import annotations

import sys
import time

from vis2plan.commands.common import (
    add_executor_args,
    executor_from_args,
    int_range,
    nonneg_float,
    nonneg_int,
    positive_int,
    probability,
    workers_of,
)

#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("out",)


def add_parser(sub) -> None:
    from sim.play_config import OperatorConfig, PlayConfig

    p = sub.add_parser(
        "play", help="generate scripted play data (play.h5) in the MuJoCo kitchen",
        description="Record N episodes of a scripted, curious teleoperator in the kitchen: 5 to 15 "
                    "random feasible sub-skills each (stove on/off; bowl to table/stove/shelf; pan to "
                    "table/stove/shelf), with pauses and idle hovering (and, with --fumbles, missed "
                    "tries that are then done again). Writes the robomimic/LIBERO "
                    "layout of DESIGN.md; failed episodes are discarded and drawn again. Each episode "
                    "is kept as it is finished (in .OUT.parts/): an interrupted recording, run again "
                    "with the same settings, goes on where it stopped.")
    p.add_argument("--episodes", type=positive_int, default=40, help="episodes to record (default 40)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="play.h5", help="output HDF5 file (default play.h5)")
    add_executor_args(p, 1, "episodes recorded")
    p.add_argument("--skills", type=int_range, default=(5, 15), metavar="MIN-MAX",
                   help="sub-skills per episode, drawn uniformly (default 5-15, as in the paper)")
    p.add_argument("--fumbles", type=probability, default=OperatorConfig.fumble_prob, metavar="P",
                   help="chance that a sub-skill is first fumbled (the hand stops beside the handle, rim "
                        "or lever and shuts on nothing) and then tried again, so that a policy sees how to "
                        f"recover from a missed grasp (default {OperatorConfig.fumble_prob:g}: none)")
    p.add_argument("--perturb", type=nonneg_float, default=OperatorConfig.perturb, metavar="M",
                   help="std in metres of a disturbance added to the hand's motion command at every step of "
                        "a sub-skill (as DART does), so that play shows the scripted skill steering back "
                        f"from off its path (default {OperatorConfig.perturb:g}: none; 0.01 is about 1 cm)")
    from sim.world import WORLDS

    p.add_argument("--world", choices=sorted(WORLDS), default=PlayConfig.world,
                   help=f"the registered world to play in (default {PlayConfig.world})")
    p.add_argument("--preview", metavar="PNG", help="also write a contact sheet of one episode")
    p.add_argument("--preview-episode", type=nonneg_int, default=0, metavar="K",
                   help="episode shown by --preview (default 0)")
    p.set_defaults(func=run)


def run(args) -> int:
    from tqdm import tqdm

    from sim import OperatorConfig, PlayConfig, PlayData, PlayDataError, episode_preview, generate_play
    from sim.playdata import check_writable

    check_writable(args.out)
    if args.preview:
        check_writable(args.preview)
        if args.preview_episode >= args.episodes:
            raise PlayDataError(f"--preview-episode {args.preview_episode} is not among the "
                                f"{args.episodes} episodes (0..{args.episodes - 1})")
    from sim.world import check_available

    check_available(args.world)  # before the progress bar: one line, nothing else
    lo, hi = args.skills
    cfg = PlayConfig(episodes=args.episodes, seed=args.seed, workers=workers_of(args), world=args.world,
                     operator=OperatorConfig(min_skills=lo, max_skills=hi, fumble_prob=args.fumbles,
                                             perturb=args.perturb))
    t0 = time.perf_counter()
    with executor_from_args(args) as ex, tqdm(total=cfg.episodes, unit="ep", desc="play", file=sys.stderr) as bar:
        frames = 0

        def progress(done: int, n: int) -> None:
            nonlocal frames
            frames += n
            bar.set_postfix(frames=frames)
            bar.update(1)

        summary = generate_play(cfg, args.out, progress, executor=ex)
    dt = time.perf_counter() - t0
    recorded = summary["frames"] - summary["resumed_frames"]
    again = (f"; {summary['resumed']} episodes kept from an interrupted run with these settings"
             if summary["resumed"] else "")
    print(f"wrote {summary['path']}: {summary['episodes']} episodes, {summary['frames']} frames; "
          f"{recorded} recorded in {dt:.1f} s ({recorded / dt:.0f} frames/s){again}; "
          f"{summary['discarded']} failed attempts discarded")
    if args.preview:
        with PlayData(args.out) as play:
            episode_preview(play, play.episodes[args.preview_episode], args.preview)
        print(f"wrote {args.preview}")
    return 0
