"""Play-data generation speed, 128x128 rendering included, on one core (target >= 300 frames/s).

Measures, in one run and pinned to one CPU core:
  * generation: the scripted operator stepping the physics and rendering RGB + segmentation
    with the toolkit's lean renderer (sim.render.CameraRenderer);
  * the same with writing play.h5 (gzip) included;
  * baseline: the same frames rendered with the stock mujoco.Renderer (RGB, then segmentation).

    python benchmarks/play_speed.py [--episodes 3] [--seed 7]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("LP_NUM_THREADS", "0")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    import mujoco
    import numpy as np

    from sim import PlayConfig, generate_play
    from sim.generate import episode_seed
    from sim.world import make_world

    env = make_world("kitchen")
    op = env.play_operator()
    op.episode(episode_seed(args.seed, 99, 0))  # warm-up (GL context, caches)
    frames, t0 = 0, time.perf_counter()
    episodes = []
    for i in range(args.episodes):
        ep = op.episode(episode_seed(args.seed, i, 0))
        frames += len(ep)
        episodes.append(ep)
    gen = frames / (time.perf_counter() - t0)

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        summary = generate_play(PlayConfig(episodes=args.episodes, seed=args.seed), os.path.join(d, "p.h5"))
        written = summary["frames"] / (time.perf_counter() - t0)
        size = os.path.getsize(os.path.join(d, "p.h5")) / summary["frames"] / 1024

    # baseline: the stock renderer on the same states
    states = np.concatenate([np.asarray(ep.states) for ep in episodes])[:2000]
    stock = mujoco.Renderer(env.model, 128, 128)
    t0 = time.perf_counter()
    for s in states:
        env.set_state(s)
        stock.update_scene(env.data, camera="agentview")
        stock.render()
        stock.enable_segmentation_rendering()
        stock.render()
        stock.disable_segmentation_rendering()
    stock_ms = (time.perf_counter() - t0) / len(states) * 1e3
    t0 = time.perf_counter()
    for s in states:
        env.set_state(s)
        env.render()
    lean_ms = (time.perf_counter() - t0) / len(states) * 1e3

    print(f"one core, {args.episodes} episodes, {frames} frames of 128x128 RGB + segmentation")
    print(f"  generation (physics + scripts + rendering): {gen:7.0f} frames/s   (target >= 300)")
    print(f"  generation + writing play.h5 (gzip):        {written:7.0f} frames/s   ({size:.1f} KiB/frame on disk)")
    print(f"  rendering per frame, lean renderer:         {lean_ms:7.3f} ms")
    print(f"  rendering per frame, stock mujoco.Renderer: {stock_ms:7.3f} ms   (baseline, {stock_ms / lean_ms:.2f}x slower)")


if __name__ == "__main__":
    main()
