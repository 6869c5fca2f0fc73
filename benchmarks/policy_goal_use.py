"""How much the learned policy's chunk depends on its goal image: its held-out error per action
dimension with the true goal, with another sample's goal, and with the observation itself as goal.

Frames are drawn from the episodes the policy's first member held out, each with the episode's own
next keyframe as goal (the kind of subgoal Vis2Plan hands it); the chunk is that member's (the
others split the play by their own seeds and trained on some of those episodes), the error that of
its executed actions against the recorded ones (normalized units, as training reports them). A policy that ignored its goal would be as good with another
sample's goal as with its own; the gap is what the goal tells it. Offline and cheap: no simulator.

    python benchmarks/policy_goal_use.py --run RUN [--samples 3000] [--json out.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

DIMS = ("x", "y", "z", "rx", "ry", "rz", "gripper")
GOALS = ("true goal", "another sample's goal", "the observation as goal")


def goal_use(ctx, samples: int, seed: int, batch: int = 500) -> dict:
    """``{goal kind: {"mae": mean, "per_dim": {dim: mean}}}`` over ``samples`` held-out frames of
    the run ``ctx`` (a RunContext), and how many frames and episodes they came from."""
    import torch

    from grounding.policy import Policy
    from grounding.policy.training import batch_inputs, sample_targets

    pol = Policy(ctx.run.load_checkpoint("policy"), views=1)
    cfg = pol.cfg
    data = ctx.policy_data(cfg)
    store = data.store
    held = [store.episodes.index(e) for e in pol.metrics.get("val_episodes") or [] if e in store.episodes]
    if not held:
        raise SystemExit("the policy's checkpoint names no held-out episodes of this run's play")
    frames = np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in held])
    rng = np.random.default_rng(seed)
    idx = np.sort(rng.choice(frames, min(samples, len(frames)), replace=False))
    goal, target = sample_targets(data, idx, replace(cfg, keyframe_goals=1.0, cross_episode_goals=0.0), rng)
    gen = torch.Generator().manual_seed(seed)
    n = cfg.execute * 7

    def errors(goals: np.ndarray) -> np.ndarray:  # (samples, 7): each one's mean over its executed steps
        out = []
        for s in range(0, len(idx), batch):
            b = slice(s, s + batch)
            inputs = batch_inputs(data, idx[b], goals[b], cfg, gen, augment=False)
            with torch.no_grad():
                pred = pol.net.sample(pol.net.condition(*inputs), gen).numpy()
            out.append(np.abs(pred[:, :n] - target[b, :n]).reshape(-1, cfg.execute, 7).mean(1))
        return np.concatenate(out)

    kinds = {GOALS[0]: goal, GOALS[1]: goal[rng.permutation(len(goal))], GOALS[2]: idx.copy()}
    table = {}
    for name, g in kinds.items():
        e = errors(g)
        table[name] = {"mae": float(e.mean()), "per_dim": {d: float(v) for d, v in zip(DIMS, e.mean(0))}}
    return {"samples": int(len(idx)), "held_out_episodes": len(held), "goals": table}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="kitchen", help="the world of the benchmark run (kitchen, libero)")
    ap.add_argument("--run", default=None, help="a run with a trained policy (default: the world's benchmark run)")
    ap.add_argument("--samples", type=int, default=3000, help="held-out frames (default 3000)")
    ap.add_argument("--seed", type=int, default=0, help="draws the frames and the other samples' goals")
    ap.add_argument("--json", metavar="FILE", help="also write the figures")
    args = ap.parse_args(argv)
    from vis2plan.context import RunContext
    from vis2plan.rundir import RunError

    from common import about, default_run, record, write_json

    if args.samples < 1:
        ap.error(f"--samples must be at least 1, not {args.samples}")
    run = args.run or default_run(args.world)
    t0 = time.perf_counter()
    try:
        ctx = RunContext(run)
        if not ctx.run.model_path("policy").exists():
            raise RunError(f"{run} has no trained policy (vis2plan train {run} --what policy)")
        r = goal_use(ctx, args.samples, args.seed)
    except RunError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    dt = time.perf_counter() - t0
    print(f"{r['samples']} frames of {r['held_out_episodes']} held-out episodes ({dt:.0f} s)\n")
    print(f"{'goal':26s} {'error':>7s}  " + "  ".join(f"{d:>7s}" for d in DIMS))
    for name, row in r["goals"].items():
        print(f"{name:26s} {row['mae']:7.4f}  " + "  ".join(f"{row['per_dim'][d]:7.3f}" for d in DIMS))
    if args.json:
        write_json(args.json, record(benchmark="policy_goal_use", **about(run, args.world), settings=vars(args),
                                     **r, seconds=dt))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
