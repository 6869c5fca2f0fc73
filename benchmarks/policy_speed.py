"""Policy inference speed on the CPU (target >= 50 chunks/s), flow-matching and regression heads,
with and without test-time augmentation (``--views``: the chunk averaged over N shifted views), one
network and an ensemble (``--ensemble``: the mean of K members' chunks, each over its views).

    python benchmarks/policy_speed.py [--run runs/bench-grounding] [--chunks 300] [--views 8] [--ensemble 2]
"""

from __future__ import annotations

import argparse
import io
import time

import numpy as np
import torch

from grounding.data import downsample
from grounding.policy import DEFAULT_VIEWS, Policy, PolicyConfig, PolicyNet, TrainedPolicy, policy_bytes


def chunks_per_second(policy: Policy, n: int) -> float:
    """Chunks per second from a 128 x 128 frame and its segmentation, counting what the closed loop
    does for every chunk: downsampling, the close-up (a gripper crop, or a wrist camera's image
    downsampled), the robot-free goal, the network."""
    from types import SimpleNamespace

    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (128, 128, 3)).astype(np.uint8)
    seg = np.zeros((128, 128), np.int32)
    seg[40:60, 60:70] = 6  # a gripper
    goal_rgb = rng.integers(0, 255, (128, 128, 3)).astype(np.uint8)
    obs = SimpleNamespace(robot0_eye_in_hand_image=rng.integers(0, 255, (128, 128, 3)).astype(np.uint8))
    prop = np.zeros(9, np.float32)
    boxes = np.zeros(4 * len(policy.cfg.objects), np.float32)

    def one():
        goal = policy.goal_image(goal_rgb, seg, [6])
        policy.act(downsample(rgb, policy.cfg.image_size), goal, prop, boxes, boxes, policy.crop(rgb, seg, [6], obs))

    for _ in range(10):
        one()
    t0 = time.perf_counter()
    for _ in range(n):
        one()
    return n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", help="use this run's trained policy (else untrained networks of the default size)")
    ap.add_argument("--chunks", type=int, default=300)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--views", type=int, default=DEFAULT_VIEWS,
                    help=f"views of the test-time augmentation to time beside 1 (default {DEFAULT_VIEWS}, eval's)")
    ap.add_argument("--ensemble", type=int, default=2,
                    help="members of the ensemble to time beside one network (default 2)")
    args = ap.parse_args()
    if args.ensemble < 1 or args.views < 1:
        ap.error("--ensemble and --views must be at least 1")
    views = sorted({1, args.views})
    torch.set_num_threads(args.threads)
    if args.run:
        from vis2plan.rundir import RunDir

        trained = RunDir(args.run).load_checkpoint("policy")
        for v in views:
            p = Policy(trained, views=v)
            close = f"wrist camera {p.cfg.wrist_camera}" if p.cfg.wrist_camera else "gripper close-up"
            print(f"trained policy ({p.cfg.head} head, {close} {p.cfg.crop_size or 'none'}, {len(p.nets)} "
                  f"member(s), {v} view(s)): {chunks_per_second(p, args.chunks):.0f} chunks/s   (target >= 50)")
    for head in ("flow", "regression"):
        cfg = PolicyConfig(head=head, objects=["a", "b", "c"])  # three objects, as in the kitchen
        for k in sorted({1, args.ensemble}):
            nets = [TrainedPolicy(PolicyNet(cfg, 4 * len(cfg.objects)), cfg, {}, []) for _ in range(k)]
            blob = policy_bytes(TrainedPolicy(nets[0].net, cfg, {}, [], members=nets[1:]))
            ckpt = torch.load(io.BytesIO(blob), weights_only=True)
            for v in views:
                p = Policy(ckpt, views=v)
                print(f"{head:10s} head, {args.threads} threads, {k} member(s), {v} view(s): "
                      f"{chunks_per_second(p, args.chunks):7.0f} chunks/s ({cfg.chunk} actions predicted, "
                      f"{cfg.execute} executed)   (target >= 50)")


if __name__ == "__main__":
    main()
