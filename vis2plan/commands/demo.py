"""``vis2plan demo``."""

from __future__ import annotations

import time

from vis2plan.commands.common import nonneg_int, positive_int

#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("out",)


def add_parser(sub) -> None:
    p = sub.add_parser("demo", help="run the whole pipeline and write RUN/report.html",
                       description="Generate play data, symbolize, export PDDL, compare A* with the PDDL planners, "
                                   "train the predictor, reachability network and policy, make visual plans for the "
                                   "paper's tasks, evaluate closed loop (the learned policy, and beside it the "
                                   "privileged oracle controller, labelled as such), and write RUN/report.html. 12 "
                                   "minutes on the README's 2-core machine (--quick: about 6); the demo prints its expected "
                                   "total once the predictor has trained. Stages whose outputs RUN already holds are "
                                   "reused, so a rerun after an interruption continues.")
    p.add_argument("--out", default="runs/demo", metavar="RUN", help="run directory (default runs/demo)")
    p.add_argument("--quick", action="store_true",
                   help="smaller settings: 10 episodes, short training, 1 trial: shows every stage at work, not how "
                        "well the method succeeds (its report says so)")
    p.add_argument("--episodes", type=positive_int, help="override the profile's number of episodes")
    p.add_argument("--steps", type=positive_int,
                   help="override every module's training steps (the policy's encoder's and heads' too)")
    p.add_argument("--trials", type=positive_int, help="override the trials per task")
    p.add_argument("--seed", type=nonneg_int, help="seed of the play data and the tasks' scenes")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.demo import profile_from, run_demo

    steps = args.steps
    profile = profile_from(args.quick, episodes=args.episodes, trials=args.trials, seed=args.seed,
                           predictor_steps=steps, reach_steps=steps, policy_encoder_steps=steps, policy_steps=steps)
    t0 = time.perf_counter()
    report = run_demo(args.out, profile)
    print(f"demo finished in {time.perf_counter() - t0:.0f} s; open {report} in a browser")
    return 0
