"""LIBERO KITCHEN_SCENE9: rendered steps/s of the toolkit's LIBERO world beside LIBERO's stock
OffScreenRenderEnv, on one core (target >= 60 rendered steps/s and >= 10x the stock env).

A rendered step is one control step (20 Hz, OSC_POSE) with its observation: agentview RGB and
instance segmentation, and eye-in-hand RGB, at 128 x 128.  Measured in one run, pinned to one
CPU core, on the same action sequence:
  * stock: LIBERO's OffScreenRenderEnv with camera_segmentations="instance" (it renders both
    cameras' RGB and segmentation, with the scene's own meshes, shadows, reflections and
    multisampling, into 640 x 480 buffers);
  * world: sim.libero.LiberoWorld (the cameras' copy of the scene with simplified meshes, no
    shadows, reflections or multisampling, buffers the size of the image, geoms outside a
    camera's view not drawn);
  * physics only: LiberoWorld without cameras (the floor under any renderer).
It writes a picture of the two renderings side by side (``--picture``).

Needs LIBERO (make install-libero):

    .venv-libero/bin/python benchmarks/libero_render_speed.py [--steps 100] [--picture PATH]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("LP_NUM_THREADS", "0")
os.environ.setdefault("MUJOCO_GL", "egl")


def _actions(n: int, seed: int):
    import numpy as np

    rng = np.random.default_rng(seed)
    # a slow wander over the table, the gripper opening and closing: the arm moves in both views
    out = np.zeros((n, 7))
    out[:, :3] = 0.4 * np.sin(np.linspace(0, 3 * np.pi, n))[:, None] * rng.uniform(-1, 1, 3)
    out[:, 6] = np.where(np.arange(n) % 40 < 20, -1.0, 1.0)
    return out


def _stock(steps: int, seed: int):
    from sim.libero import scene

    core, _ = scene.libero_modules()
    from libero.libero.envs import OffScreenRenderEnv

    bddl = os.path.join(core.get_libero_path("bddl_files"), scene.SUITE, scene.BDDL_FILE)
    env = OffScreenRenderEnv(bddl_file_name=bddl, camera_heights=scene.IMAGE_SIZE, camera_widths=scene.IMAGE_SIZE,
                             camera_segmentations="instance")
    env.seed(seed)
    env.reset()
    acts = _actions(steps, seed)
    obs = env.step(acts[0])[0]  # warm-up
    t0 = time.perf_counter()
    for a in acts:
        obs = env.step(a)[0]
    rate = steps / (time.perf_counter() - t0)
    state = env.get_sim_state()
    pictures = (obs["agentview_image"][::-1].copy(), obs["robot0_eye_in_hand_image"][::-1].copy())
    env.close()
    return rate, state, pictures


def _world(steps: int, seed: int, render: bool, state=None):
    from sim.libero import LiberoWorld

    w = LiberoWorld(render=render)
    w.reset(seed)
    acts = _actions(steps, seed)
    w.step(acts[0])
    t0 = time.perf_counter()
    for a in acts:
        w.step(a)
    rate = steps / (time.perf_counter() - t0)
    pictures, faces = None, w.camera_faces
    if render and state is not None:
        w.set_state(state)  # the stock env's last state, photographed by the world's cameras
        obs = w.observe()
        pictures = (obs.agentview_image, obs.robot0_eye_in_hand_image, obs.agentview_segmentation)
    w.close()
    return rate, pictures, faces


def _picture(path: str, stock, ours) -> None:
    import cv2
    import numpy as np

    seg = ours[2].astype(np.int32)
    colours = np.array([[30, 30, 30], [200, 180, 140], [70, 130, 230], [60, 200, 90], [230, 200, 40],
                        [230, 80, 60], [200, 60, 200]], np.uint8)
    seg_rgb = colours[np.clip(seg, 0, len(colours) - 1)]
    top = np.hstack([stock[0], stock[1], np.zeros_like(seg_rgb)])
    bottom = np.hstack([ours[0], ours[1], seg_rgb])
    img = cv2.resize(np.vstack([top, bottom]), None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    for text, y in (("stock OffScreenRenderEnv: agentview, eye-in-hand", 18),
                    ("LiberoWorld: agentview, eye-in-hand, segmentation", img.shape[0] // 2 + 18)):
        cv2.putText(img, text, (6, y), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    cv2.imwrite(path, img[..., ::-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100, help="control steps timed per renderer (default 100)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--picture", default="runs/bench-libero/render_side_by_side.png",
                    help="where the side-by-side picture goes")
    args = ap.parse_args()
    if args.steps < 1:
        raise SystemExit(f"--steps must be at least 1, got {args.steps}")
    from sim.libero.scene import LiberoUnavailable

    if hasattr(os, "sched_setaffinity"):  # the last core: the first also serves the machine's interrupts
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
    try:
        stock, state, stock_pics = _stock(args.steps, args.seed)
        ours, our_pics, faces = _world(args.steps, args.seed, True, state)
        physics, _, _ = _world(args.steps, args.seed, False)
    except LiberoUnavailable as e:
        sys.exit(str(e))
    _picture(args.picture, stock_pics, our_pics)
    print(f"LIBERO KITCHEN_SCENE9, 128x128, one core ({os.cpu_count()} visible), {args.steps} control steps each")
    print(f"{'':34s}{'steps/s':>9s}{'ms/step':>9s}")
    for name, rate in (("stock OffScreenRenderEnv", stock), ("LiberoWorld (both cameras + seg)", ours),
                       ("physics only (no cameras)", physics)):
        print(f"{name:34s}{rate:9.1f}{1000 / rate:9.1f}")
    print(f"speed-up over stock: {ours / stock:.1f}x   (targets: >= 60 steps/s, >= 10x stock)")
    print(f"visual mesh faces: {faces[0]} in the scene, {faces[1]} in the cameras' copy")
    print(f"picture: {args.picture}")


if __name__ == "__main__":
    main()
