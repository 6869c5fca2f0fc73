"""``vis2plan import``."""

from __future__ import annotations

import sys
import time

from vis2plan.commands.common import add_executor_args, executor_from_args, positive_int

#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("out",)


def add_parser(sub) -> None:
    from sim.world import WORLDS

    p = sub.add_parser(
        "import", help="import a LIBERO / Mimicplay dataset (robomimic HDF5 with states) as play.h5",
        description="Make a play.h5 from a robomimic-layout HDF5 file that stores simulator states, such "
                    "as LIBERO's datasets (obs/agentview_rgb, obs/eye_in_hand_rgb, ee_pos, gripper_states, "
                    "joint_states, actions, states; bddl_file_name) or Mimicplay's play data (robomimic "
                    "naming). Such files have no segmentation: every stored state is replayed in the world's "
                    "simulator (set, not stepped) and the scene camera, its instance segmentation and the "
                    "eye-in-hand camera are rendered upright at --image-size. Actions are kept; proprioception "
                    "comes from the replayed state and is checked against the file's own record. A file of "
                    "another scene, or without states, is refused. gt/ holds the simulator's predicates "
                    "(evaluation only). The output appears only when complete.")
    p.add_argument("file", metavar="FILE.hdf5", help="the dataset to import (it is only read)")
    p.add_argument("--world", choices=sorted(WORLDS), default="libero",
                   help="the world whose simulator replays the states (default libero: KITCHEN_SCENE9)")
    p.add_argument("--out", required=True, metavar="PLAY.h5", help="the play.h5 to write")
    p.add_argument("--image-size", type=positive_int, default=None, metavar="N",
                   help="rendered images are N x N (default: the file's own size, else 128)")
    p.add_argument("--episodes", type=positive_int, default=None, metavar="K",
                   help="import only the first K episodes (default all)")
    add_executor_args(p, 1, "episodes replayed")
    p.set_defaults(func=run)


def run(args) -> int:
    from tqdm import tqdm

    from sim.importer import plan_import, run_import

    plan = plan_import(args.file, args.out, args.world, args.image_size, args.episodes)  # every check first
    t0 = time.perf_counter()
    with executor_from_args(args) as ex, tqdm(total=len(plan.episodes), unit="ep", desc="import",
                                              file=sys.stderr) as bar:
        frames = 0

        def progress(done: int, n: int) -> None:
            nonlocal frames
            frames += n
            bar.set_postfix(frames=frames)
            bar.update(done)

        summary = run_import(plan, progress=progress, executor=ex)
    dt = time.perf_counter() - t0
    print(f"wrote {summary['path']}: {summary['episodes']} episodes, {summary['frames']} frames re-rendered at "
          f"{summary['image_size']}x{summary['image_size']} in {dt:.1f} s ({summary['frames'] / dt:.0f} frames/s)")
    return 0
