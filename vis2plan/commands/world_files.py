"""``vis2plan world-files``."""

from __future__ import annotations

from vis2plan.commands.common import positive_int

#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("out",)


def add_parser(sub) -> None:
    from sim.world import WORLDS

    p = sub.add_parser(
        "world-files", help="a world's robot model and camera calibration, for vis2plan track --robot-model",
        description="Write what a real robot's owner has and a simulator's play does not show: the robot "
                    "alone as a self-contained MJCF (DIR/robot.xml: its bodies, joints and drawn meshes, "
                    "nothing of the scene but the table its mount stands in) and the scene camera's "
                    "calibration (DIR/camera.json: OpenCV intrinsics and pose). With them `vis2plan track "
                    "PLAY --robot-model DIR/robot.xml --camera DIR/camera.json` renders the robot's exact mask "
                    "from the play's proprioception, so play (or an imported file) of the world can be "
                    "tracked without its segmentation. Existing files in DIR are replaced.")
    p.add_argument("--world", choices=sorted(WORLDS), default="kitchen", help="the world (default kitchen)")
    p.add_argument("--out", required=True, metavar="DIR", help="the folder to write robot.xml and camera.json into")
    p.add_argument("--image-size", type=positive_int, default=None, metavar="N",
                   help="the images' size the camera file is for (default: the world's, 128)")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    from sim.world import check_available, make_world, world_class

    check_available(args.world)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"--out {out} is a file, not a folder")
    size = args.image_size or getattr(world_class(args.world), "image_size_default", 128)
    world = make_world(args.world, image_size=size)
    try:
        robot, camera = world.robot_files(out)
    finally:
        world.close()
    print(f"wrote {robot} and {camera} ({args.world}, {size}x{size} images); track with: vis2plan track PLAY "
          f"--objects ... --marks MARKS --robot-model {robot} --camera {camera} --out TRACKED")
    return 0
