"""Success rate of each scripted sub-skill (target: kitchen >= 0.98 over >= 200 attempts each,
LIBERO >= 0.90 over >= 50).

Runs random feasible sub-skill sequences from the world's initial state, preferring the
least-tried sub-skill so that every one gets its attempts, and counts how often each achieves its
predicate without disturbing the other objects.  A failure ends that episode, as in data
generation.  ``--workers`` runs that many such loops in parallel, each with its own seeds and its
share of the attempts.

    python benchmarks/skill_success.py [--world kitchen] [--attempts 200] [--seed 1000] [--workers 1]
    .venv-libero/bin/python benchmarks/skill_success.py --world libero --attempts 50 --workers 2
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing as mp
import time

TARGETS = {"kitchen": 0.98, "libero": 0.90}


def _loop(job):
    """One worker: ``(tried, ok, failure reasons)`` until every sub-skill has ``attempts`` tries."""
    world_name, attempts, seed = job
    import numpy as np

    from sim.episode import Episode, EpisodeFailed
    from sim.kitchen.skills import feasible_skills  # the worlds share their sub-skills' names
    from sim.world import make_world

    env = make_world(world_name, render=False)  # the physics and the scripts are what is measured
    op = env.play_operator()
    skills = env.skills
    tried, ok, reasons = collections.Counter(), collections.Counter(), collections.Counter()
    start = seed
    while min(tried[s] for s in skills) < attempts:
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
    return tried, ok, reasons, seed - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="kitchen", help="the registered world (kitchen, libero)")
    ap.add_argument("--attempts", type=int, default=None,
                    help="attempts per sub-skill (default 200 in the kitchen, 50 in LIBERO)")
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    from sim.world import world_class

    skills = world_class(args.world).skills
    attempts = args.attempts or (50 if args.world == "libero" else 200)
    workers = max(1, args.workers)
    share = -(-attempts // workers)
    jobs = [(args.world, share, args.seed + 100_000 * k) for k in range(workers)]
    t0 = time.perf_counter()
    if workers == 1:
        results = [_loop(jobs[0])]
    else:
        with mp.get_context("spawn").Pool(workers) as pool:
            results = pool.map(_loop, jobs)
    tried, ok, reasons = collections.Counter(), collections.Counter(), collections.Counter()
    for t, o, r, _ in results:
        tried.update(t)
        ok.update(o)
        reasons.update(r)
    target = TARGETS.get(args.world, 0.9)
    print(f"{args.world}: {'sub-skill':16s} {'success':>9s} {'attempts':>9s} {'rate':>6s}")
    for s in skills:
        print(f"{'':{len(args.world) + 2}s}{s:16s} {ok[s]:9d} {tried[s]:9d} {ok[s] / max(tried[s], 1):6.3f}")
    total_ok, total = sum(ok.values()), sum(tried.values())
    worst = min(ok[s] / max(tried[s], 1) for s in skills)
    print(f"{'':{len(args.world) + 2}s}{'all':16s} {total_ok:9d} {total:9d} {total_ok / total:6.3f}   "
          f"(target >= {target:.2f} per sub-skill: {'met' if worst >= target else 'NOT met'}, worst {worst:.3f})")
    for r, n in reasons.most_common(10):
        print(f"  failure x{n}: {r}")
    print(f"{time.perf_counter() - t0:.0f} s, {sum(r[3] for r in results)} episodes, {workers} worker(s)")


if __name__ == "__main__":
    main()
