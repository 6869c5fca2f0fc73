"""``vis2plan track``."""

from __future__ import annotations

import sys
import time

from vis2plan.commands.common import add_executor_args, executor_from_args, name_list, nonneg_int, workers_of


def _setting(text: str) -> tuple[str, str]:
    import argparse

    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return key.strip(), value.strip()


#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("out",)


def add_parser(sub) -> None:
    from sim.layout import IMAGE, SEGMENTATION

    p = sub.add_parser(
        "track", help="object masks from RGB video alone: mark each object once, track it through the play",
        description="For play data without a simulator's segmentation (a real camera's video, a dataset "
                    "outside its simulator): the task objects, marked once on one frame (a box, a few points "
                    "or a label PNG per object, in a small JSON file; the robot too, optionally, as \"robot\"), "
                    "are found and tracked through every episode, and the masks are written into a copy of "
                    "the dataset as its segmentation, so that symbolize and every later command work "
                    "unchanged. Resumable by episode (an interrupted run goes on where it stopped); the input "
                    "is never written to. Reads the images only: never a segmentation, never gt/.")
    p.add_argument("play", metavar="PLAY.h5", help="play data in the robomimic/LIBERO layout (RGB images needed)")
    p.add_argument("--objects", required=True, type=name_list, help="comma-separated task objects, as named in the marks (owlv2: the text each is found by)")
    p.add_argument("--marks", default="", metavar="MARKS.json",
                   help='(needed by propagate and sam2) the marked frame(s): {"episode": "demo_0", "frame": 0, "objects": {"bowl": {"box": '
                        '[x0, y0, x1, y1]}, "pan": {"points": [[x, y], ...]}, "stove": {"label": 3}}, '
                        '"robot": {"box": [...]}, "label_image": "marks.png"}; or {"frames": [...]} with a '
                        "frame per episode (the first marks the whole dataset)")
    p.add_argument("--out", required=True, metavar="OUT.h5", help="the copy with the masks (never the input)")
    p.add_argument("--method", default="propagate",
                   help="propagate (the default: weight-free, numpy and OpenCV; masks carried frame to frame "
                        "from the marked frame) or owlv2:CKPT (the objects found by name in each episode's first "
                        "frame by OWLv2, an open-vocabulary detector, from a local transformers checkpoint, then "
                        "propagated; no marks needed) or sam2:CKPT (the marked masks followed by SAM 2's video "
                        "predictor, from a local transformers Sam2VideoModel checkpoint); nothing is downloaded")
    p.add_argument("--set", dest="settings", type=_setting, action="append", default=[], metavar="NAME=VALUE",
                   help="a setting of the method (repeatable), e.g. --set search=10; propagate's settings are "
                        "the fields of track.propagate.PropagateConfig; owlv2 takes those and robot=QUERY "
                        "(default 'robot gripper'; empty: no robot) and min_score=S; sam2 takes device=cpu|cuda and "
                        "threshold=LOGIT")
    p.add_argument("--robot-model", default="", metavar="FILE",
                   help="the robot's model (MJCF or URDF, as MuJoCo loads it): its mask is then rendered for "
                        "every frame from the dataset's proprioception through --camera, exact, and the tracker "
                        "never has to tell the hand from an object (propagate only; `vis2plan world-files` "
                        "writes both files for the kitchen and LIBERO; docs/tracking.md)")
    p.add_argument("--camera", default="", metavar="FILE",
                   help="the camera's calibration, JSON or YAML: width, height, fx, fy, cx, cy (or K), position "
                        "and rotation (world from camera, OpenCV axes: x right, y down, z forward) or quaternion")
    p.add_argument("--proprio", type=name_list, default=[], metavar="KEY,...",
                   help="the dataset keys whose values, side by side, are the robot model's joint positions "
                        "(default: obs/robot0_eef_pos,obs/robot0_eef_quat,obs/robot0_gripper_qpos for a model whose "
                        "first joint is free, a floating gripper; else obs/robot0_joint_pos,obs/robot0_gripper_qpos)")
    p.add_argument("--image-key", default=IMAGE, help=f"the RGB stream to track (default {IMAGE})")
    p.add_argument("--segmentation-key", default=SEGMENTATION,
                   help=f"where the masks go in the copy (default {SEGMENTATION}, where symbolize looks)")
    add_executor_args(p, 2, "episodes tracked")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (GrabCut of box and point marks)")
    p.set_defaults(func=run)


def run(args) -> int:
    from tqdm import tqdm

    from track.run import TrackConfig, TrackJob

    cfg = TrackConfig(objects=args.objects, marks=args.marks, method=args.method, image_key=args.image_key,
                      segmentation_key=args.segmentation_key, workers=workers_of(args), seed=args.seed,
                      settings=dict(args.settings), robot_model=args.robot_model, camera=args.camera,
                      proprio=list(args.proprio))
    job = TrackJob(args.play, args.out, cfg)  # every check first: a bad input is one line, no bar
    total, n_eps = job.total, len(job.episodes)
    t0 = time.perf_counter()
    with executor_from_args(args) as ex, \
            tqdm(total=total, unit="frame", unit_scale=True, desc="track", file=sys.stderr) as bar:
        resumed = 0

        def progress(ep: str, frames: int, was_done: bool) -> None:
            nonlocal resumed
            resumed += int(was_done)
            bar.set_postfix(episode=ep, resumed=resumed)
            bar.update(frames)

        out = job.run(progress, ex)
    dt = time.perf_counter() - t0
    print(f"wrote {out}: {n_eps} episodes, {total} frames tracked with {args.method} in {dt:.1f} s "
          f"({total / dt:.0f} frames/s{f'; {resumed} episodes resumed' if resumed else ''}); "
          f"symbolize it with: vis2plan symbolize {out} --objects {','.join(args.objects)} --out RUN")
    return 0
