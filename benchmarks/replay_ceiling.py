"""What the policy's way of acting can reach at best: the play's own motion replayed from each
sub-skill's context under each execution scheme, no network involved.

From the same contexts as ``benchmarks/policy_skills.py`` (a sub-skill's first frame in recorded
play, its goal the frame at the end of the pause after it) the simulator is set to the stored state
and the recorded motion up to the goal frame is replayed as

  * ``actions``: the play's actions as recorded (the simulator's determinism);
  * ``positions``: every step steered toward the recorded next hand position (targets fixed in
    the world: the hand's lag never adds up);
  * ``chunks``: as the learned policy acts, chunks of ``--execute`` steps whose targets are the
    recorded displacements from the chunk's start, started from where the hand is: a perfect
    prediction of the play's relative motion, executed open loop;
  * ``chunks+carry``: the same, each chunk's targets going on from the last chunk's last target
    (``vis2plan eval --carry``).

The wrist and gripper commands are the recorded ones in every scheme.  A context succeeds when the
simulator's predicates show every object as the goal frame's ground truth does.  PRIVILEGED,
simulator side (stored states, ``gt/``): a diagnostic of the action representation, not of a method.

    .venv-libero/bin/python benchmarks/replay_ceiling.py --world libero --play runs/bench-libero/play.h5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from grounding.policy.steering import chunk_start, steer

sys.path.insert(0, str(Path(__file__).resolve().parent))

SCHEMES = ("actions", "positions", "chunks", "chunks+carry")


def replay(env, actions: np.ndarray, hand: np.ndarray, scheme: str, gain: float, high: np.ndarray,
           execute: int, carry_m: float) -> None:
    """Replay ``actions`` (T, 7) whose hand positions after each step are ``hand[1:]`` (``hand[0]``:
    before the first) under ``scheme``."""
    def go(a, target):
        a = a.copy()
        a[:3] = steer(target, env.grip_pos(), gain, high)
        env.apply_action(a)

    if scheme == "actions":
        for a in actions:
            env.apply_action(a)
    elif scheme == "positions":
        for t, a in enumerate(actions):
            go(a, hand[t + 1])
    else:
        last = None
        for t0 in range(0, len(actions), execute):
            start = chunk_start(env.grip_pos(), last if scheme == "chunks+carry" else None, carry_m)
            for t in range(t0, min(t0 + execute, len(actions))):
                last = start + hand[t + 1] - hand[t0]
                go(actions[t], last)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="kitchen", help="the play's world (kitchen, libero)")
    ap.add_argument("--play", required=True, help="recorded play with simulator states (play.h5)")
    ap.add_argument("--contexts", type=int, default=10, help="contexts per sub-skill (default 10)")
    ap.add_argument("--seed", type=int, default=3000, help="draws the contexts (policy_skills.py's --seed)")
    ap.add_argument("--execute", type=int, default=8, help="actions per chunk (default 8, the policy's)")
    ap.add_argument("--carry", type=float, default=0.05, metavar="M", help="chunks+carry's limit (default 0.05 m)")
    ap.add_argument("--settle", type=int, default=20,
                    help="steps of no motion (the last gripper command held) before judging (default 20)")
    ap.add_argument("--schemes", default=",".join(SCHEMES), help=f"comma-separated, of {', '.join(SCHEMES)}")
    ap.add_argument("--json", metavar="FILE", help="also write the table and every context's outcome")
    args = ap.parse_args()
    schemes = [s.strip() for s in args.schemes.split(",") if s.strip()]
    bad = [s for s in schemes if s not in SCHEMES]
    if bad:
        ap.error(f"unknown scheme {bad[0]!r}; use {', '.join(SCHEMES)}")
    if args.execute < 1:
        ap.error(f"--execute must be at least 1, not {args.execute}")
    from policy_skills import draw_contexts

    from grounding.closed_loop import trial_seed
    from grounding.config import PolicyConfig
    from grounding.policy.data import action_high
    from sim import PlayData, PlayDataError
    from sim.task import satisfied
    from sim.world import UnknownWorld, make_world, world_settings

    try:
        play = PlayData(args.play)
        env = make_world(args.world, render=False)
    except (PlayDataError, UnknownWorld) as e:
        raise SystemExit(f"error: {e}") from None
    gain = world_settings(args.world, "policy").get("position_gain", PolicyConfig.position_gain)
    high = np.asarray(action_high(play), float)
    drawn = draw_contexts(play, args.contexts, args.seed)
    print(f"{sum(map(len, drawn.values()))} contexts from {args.play}; chunks of {args.execute}, "
          f"position gain {gain:g}", flush=True)
    t0 = time.perf_counter()
    results = []
    for i, (skill, cs) in enumerate(drawn.items()):
        for k, c in enumerate(cs):
            target = play.ground_truth(c.episode).state_names(c.goal)
            actions = play.actions(c.episode)[c.start:c.goal]
            hand = np.asarray(play.proprio(c.episode)["eef_pos"][c.start:c.goal + 1], float)
            start = play.states(c.episode, slice(c.start, c.start + 1))[0]
            row = {"skill": skill, "episode": c.episode, "start": c.start, "goal": c.goal}
            for scheme in schemes:
                env.reset(trial_seed(args.seed, i, k))
                env.set_state(start)
                replay(env, actions, hand, scheme, gain, high, args.execute, args.carry)
                rest = actions[-1].copy()
                rest[:6] = 0
                for _ in range(args.settle):
                    env.apply_action(rest)
                row[scheme] = bool(satisfied(env, target))
                row[f"{scheme}_miss_cm"] = round(float(np.linalg.norm(env.grip_pos() - hand[-1])) * 100, 2)
            results.append(row)
            print(f"  {skill:15s} {c.episode}:{c.start:<5d} " +
                  "  ".join(f"{s} {'ok' if row[s] else '--'} ({row[s + '_miss_cm']:.1f} cm)" for s in schemes),
                  flush=True)
    dt = time.perf_counter() - t0
    table = {s: {scheme: float(np.mean([r[scheme] for r in results if r["skill"] == s])) for scheme in schemes}
             for s in drawn if drawn[s]}
    mean = {scheme: float(np.mean([row[scheme] for row in table.values()])) for scheme in schemes}
    print("\nsub-skill        " + "".join(f"{s:>14s}" for s in schemes) + f"   ({dt:.0f} s)")
    for s, row in table.items():
        print(f"{s:15s}  " + "".join(f"{row[x]:14.2f}" for x in schemes))
    print(f"{'mean':15s}  " + "".join(f"{mean[x]:14.2f}" for x in schemes))
    if args.json:
        from common import record, write_json

        write_json(args.json, record(benchmark="replay_ceiling", world=args.world, settings=vars(args),
                                     position_gain=gain, table={"skills": table, "mean": mean},
                                     contexts=results, seconds=dt))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
