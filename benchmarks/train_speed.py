"""Policy training speed on the CPU: an ensemble's members trained in turn (each with all the
threads, ``--member-workers 1``) against side by side (one thread each, the default), on a run's
play data, with the recipe's time for its steps estimated from each rate.

    python benchmarks/train_speed.py [--run runs/bench-grounding] [--steps 1500] [--ensemble 2] [--threads 2]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from grounding.policy import PolicyConfig, train_ensemble
from sim.world import world_settings
from vis2plan.context import RunContext

from common import DEFAULT_RUN


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=str(DEFAULT_RUN), help=f"a run with play data and symbols (default {DEFAULT_RUN})")
    ap.add_argument("--steps", type=int, default=1500, help="steps per member timed (default 1500)")
    ap.add_argument("--ensemble", type=int, default=PolicyConfig.ensemble,
                    help=f"members (default {PolicyConfig.ensemble}, the recipe's)")
    ap.add_argument("--threads", type=int, default=2, help="the machine's threads (default 2)")
    args = ap.parse_args()
    if min(args.steps, args.ensemble, args.threads) < 1:
        ap.error("--steps, --ensemble and --threads must be at least 1")
    ctx = RunContext(args.run)
    store = ctx.frame_store(quiet=False)
    recipe = PolicyConfig(objects=list(ctx.graph.objects), image_size=store.size, ensemble=args.ensemble,
                          threads=args.threads, **world_settings(ctx.world_name, "policy"))
    data = ctx.policy_data(recipe, quiet=False)
    total = args.steps * args.ensemble
    print(f"{args.run}: {len(store.episodes)} episodes; {args.ensemble} members x {args.steps} steps, "
          f"{args.threads} threads")
    for label, workers in (("in turn", 1), ("side by side", args.ensemble)):
        cfg = replace(recipe, steps=args.steps, member_workers=workers)
        t0 = time.perf_counter()
        train_ensemble(data, cfg)
        rate = total / (time.perf_counter() - t0)
        print(f"  {label:13s} ({workers} at a time): {rate:5.1f} steps/s together; the recipe's "
              f"{args.ensemble} x {recipe.steps} steps would take {recipe.steps * args.ensemble / rate / 60:.1f} min")


if __name__ == "__main__":
    main()
