"""Success rate of each scripted sub-skill (target >= 0.98 over >= 200 attempts each).

Runs random feasible sub-skill sequences from the paper's initial state, preferring the least-tried
sub-skill so that every one gets its attempts, and counts how often each achieves its predicate
without disturbing the other objects.  A failure ends that episode, as in data generation.

    python benchmarks/skill_success.py [--attempts 200] [--seed 1000]
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from sim import SKILLS, EpisodeFailed
from sim.world import make_world
from sim.operator import Episode
from sim.skills import feasible_skills


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--attempts", type=int, default=200, help="attempts per sub-skill (default 200)")
    ap.add_argument("--seed", type=int, default=1000)
    args = ap.parse_args()
    env = make_world("kitchen", render=False)  # the physics and the scripts are what is measured
    op = env.play_operator()
    tried, ok = collections.Counter(), collections.Counter()
    reasons = collections.Counter()
    seed, t0 = args.seed, time.perf_counter()
    while min(tried[s] for s in SKILLS) < args.attempts:
        rng = np.random.default_rng(seed)
        seed += 1
        obs = env.reset(int(rng.integers(2**31)))
        ep = Episode(seed=seed)
        try:
            for _ in range(15):
                obs = op.pause(ep, obs, rng)
                options = sorted(feasible_skills(env.object_states()), key=lambda s: tried[s])
                name = options[0] if rng.random() < 0.7 else options[int(rng.integers(len(options)))]
                tried[name] += 1
                obs = op.run_skill(ep, obs, name, rng)
                ok[name] += 1
        except EpisodeFailed as e:
            reasons[e.reason] += 1
    print(f"{'sub-skill':16s} {'success':>9s} {'attempts':>9s} {'rate':>6s}")
    for s in SKILLS:
        print(f"{s:16s} {ok[s]:9d} {tried[s]:9d} {ok[s] / tried[s]:6.3f}")
    total_ok, total = sum(ok.values()), sum(tried.values())
    print(f"{'all':16s} {total_ok:9d} {total:9d} {total_ok / total:6.3f}   (target >= 0.98 per sub-skill)")
    for r, n in reasons.most_common(10):
        print(f"  failure x{n}: {r}")
    print(f"{time.perf_counter() - t0:.0f} s, {seed - args.seed} episodes")


if __name__ == "__main__":
    main()
