"""Policy training speed on the CPU: an ensemble's members trained in turn (each with all the
threads, ``--member-workers 1``) against side by side (one thread each, the default), on a run's
play data, with the recipe's time for its steps estimated from each rate; and the frozen-encoder
recipe (``--encoder frozen``): its encoder's steps, its feature bank and its members' head steps
timed apart, and the whole recipe's time for ``--encoder-steps`` and ``--head-steps`` estimated.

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
    ap.add_argument("--encoder-steps", type=int, default=PolicyConfig.encoder_steps,
                    help=f"the frozen recipe's encoder steps estimated for (default {PolicyConfig.encoder_steps})")
    ap.add_argument("--head-steps", type=int, default=PolicyConfig.steps,
                    help=f"the frozen recipe's head steps per member estimated for (default {PolicyConfig.steps})")
    ap.add_argument("--feature-views", type=int, default=PolicyConfig.feature_views,
                    help=f"the frozen recipe's feature views (default {PolicyConfig.feature_views})")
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
        print(f"  {label:13s} ({workers} at a time): {rate:5.1f} steps/s together; the end-to-end recipe's "
              f"{args.ensemble} x {recipe.steps} steps would take {recipe.steps * args.ensemble / rate / 60:.1f} min")
    cfg = replace(recipe, encoder="frozen", encoder_steps=args.steps, steps=args.steps, member_workers=0,
                  feature_views=args.feature_views)
    m = train_ensemble(data, cfg).metrics
    enc, heads = m["encoder"], max(x["train_s"] for x in m["members"])
    est = enc["train_s"] * args.encoder_steps / args.steps + enc["features_s"] + heads * args.head_steps / args.steps
    print(f"  frozen encoder: {args.steps / enc['train_s']:5.1f} encoder steps/s ({args.threads} threads), features "
          f"of every frame in {enc['feature_views']} views {enc['features_s']:.0f} s, {args.ensemble} members' heads "
          f"side by side {args.ensemble * args.steps / heads:5.0f} steps/s together; the recipe's "
          f"{args.encoder_steps} encoder + {args.ensemble} x {args.head_steps} head steps would take {est / 60:.1f} min "
          f"({args.ensemble} x {args.head_steps} head steps alone, with the encoder in the run's cache: "
          f"{heads * args.head_steps / args.steps / 60:.1f} min)")


if __name__ == "__main__":
    main()
