"""Where closed-loop trials fail: each trial's labelled states, plans and withdrawals, step by step.

The success table says how often a row fails; this says why. It runs trials of one row of
success.py's table (the same trial seeds), with the closed loop's trace on, and prints for each
trial what the labeller saw change, every new symbolic plan (as the PDDL's actions, with how many
times the play showed each transition), the hand's withdrawals, and which of the task's stages the
world's predicates counted. Each failed trial ends with a one-line diagnosis:

- ``stuck``: the last plan's first transition never happened (the policy could not reach the subgoal
  image; the transition's play count says whether the data rarely shows it);
- ``undone``: a stage the predicates had counted no longer held at the end (a later step undid it);
- ``goal not seen``: the labeller thought the goal reached while the predicates did not;
- ``budget``: the plan was moving, the task's steps ran out.

A table of the diagnoses per task closes the output.

    python benchmarks/trace_trials.py --run runs/bench-grounding --goals final --tasks long --trials 5
    python benchmarks/trace_trials.py --policy ~/.cache/vis2plan/policies/KEY/policy.pt --failed-only
    python benchmarks/trace_trials.py --tasks bowl_shelf_pan_shelf --trials 1 --sheets /tmp/sheets --every 40

``--sheets DIR`` also writes each printed trial's rollout as a contact sheet
(``DIR/<task>-trial<k>.png``, a frame every ``--every`` steps, captioned with its step), to see
what the hand did where the trace says it stuck.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

from grounding.closed_loop import run_trial
from grounding.config import GOAL_MODES
from vis2plan.context import RunContext

from common import DEFAULT_RUN, trained_run, write_sheet
from success import ROWS, row_settings


def _changes(prev: dict | None, state: dict) -> str:
    return ", ".join(f"{o}={s}" for o, s in state.items() if prev is None or prev.get(o) != s)


def describe(trace: list[tuple], graph, names) -> list[str]:
    """The trace's events as lines (``names``: the PDDL's action names of the graph's changes)."""
    counts = {(e.src, e.dst): e.count for e in graph.edges}
    lines, prev_state, prev_plan = [], None, None
    for ev in trace:
        kind, step = ev[0], ev[1]
        if kind == "state":
            state, node = ev[2], ev[3]
            lines.append(f"  {step:5d}  sees {_changes(prev_state, state) or 'the same'}"
                         + (f" (node {node})" if node is not None else " (no observed state)"))
            prev_state = state
        elif kind == "plan" and ev[2] != prev_plan:
            current, nodes = ev[3], ev[2]
            steps, src = [], current
            for n in nodes:
                act = names.step(src, n)
                steps.append(f"{act} [{counts.get((src, n), 0)}x in play]")
                src = n
            lines.append(f"  {step:5d}  plans " + (" -> ".join(steps) or "nothing (at the goal)"))
            prev_plan = nodes
        elif kind == "withdraw":
            lines.append(f"  {step:5d}  withdraws the hand to try again")
        elif kind == "end":
            lines.append(f"  {step:5d}  ends; the stages that hold: " + " ".join("yes" if h else "no" for h in ev[2]))
    return lines


def diagnose(result, trace: list[tuple], goal_state: dict | None) -> str:
    """One word for a failed trial (see the module's docstring)."""
    if result.success:
        return "success"
    if result.message:
        return "error"
    states = [ev for ev in trace if ev[0] == "state"]
    last = states[-1][2] if states else {}
    if goal_state and all(last.get(o) == s for o, s in goal_state.items()):
        return "goal not seen"
    end = trace[-1][2] if trace and trace[-1][0] == "end" else None
    if end is not None and round(result.subgoal_rate * len(end)) > sum(end):  # counted once, not held now
        return "undone"
    plans = [ev for ev in trace if ev[0] == "plan" and ev[2]]
    if plans:
        current, step = plans[-1][3], plans[-1][1]
        moved = any(ev[1] > step and ev[3] is not None and ev[3] != current for ev in states)
        if not moved:
            return "stuck"
    return "budget"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", default=DEFAULT_RUN, help=f"a trained run (default {DEFAULT_RUN})")
    ap.add_argument("--policy", default=None, help="a policy checkpoint instead of the run's own (say a policy_ab "
                                                   "training's policy.pt)")
    ap.add_argument("--row", default="vis2plan-astar", choices=list(ROWS), help="the row of success.py's table")
    ap.add_argument("--goals", default="final", choices=GOAL_MODES, help="how the goals are given (default final)")
    ap.add_argument("--tasks", default="long", help="short, long or task names (default long)")
    ap.add_argument("--trials", type=int, default=5, help="trials per task (default 5: success.py's first five)")
    ap.add_argument("--seed", type=int, default=0, help="base seed of the trials (default 0: success.py's; trace on "
                                                        "another, say 1, to mend without tuning to the measured trials)")
    ap.add_argument("--failed-only", action="store_true", help="print only the failed trials' traces")
    ap.add_argument("--sheets", default=None, metavar="DIR",
                    help="also write each printed trial's rollout as a contact sheet, DIR/<task>-trial<k>.png")
    ap.add_argument("--every", type=int, default=50, help="with --sheets: steps between its frames (default 50)")
    args = ap.parse_args()
    if args.trials < 1:
        ap.error(f"--trials must be at least 1, not {args.trials}")
    if args.every < 1:
        ap.error(f"--every must be at least 1, not {args.every}")
    if args.sheets:
        try:
            Path(args.sheets).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            ap.error(f"--sheets {args.sheets}: cannot make the directory ({e.strerror})")
    run = trained_run(args.run, policy=args.policy is None)
    ctx = RunContext(run.path)
    all_tasks = ctx.tasks("all")
    tasks = ctx.tasks(args.tasks)
    _, cfg, seed, goal_cache = row_settings(args.row, run.path, seed=args.seed, goals=args.goals)
    loop = ctx.closed_loop(cfg.method, cfg.controller, cfg.planner, cfg=cfg,
                           policy_path=Path(args.policy).expanduser() if args.policy else None)
    from pddl_out.encoding import Names
    from sim.world import make_world, world_name_of

    names = Names(loop.graph, ctx.aliases)
    goal_world = make_world(world_name_of(loop.play))
    tally: dict[str, Counter] = {}
    try:
        for task in tasks:
            ti = [t.name for t in all_tasks].index(task.name)
            tally[task.name] = Counter()
            for trial in range(args.trials):
                loop.trace = []
                r = run_trial(loop, goal_world, task, ti, trial, seed, goal_cache=goal_cache,
                              record_every=args.every if args.sheets else 0)
                why = diagnose(r, loop.trace, loop.last_goal_state)
                tally[task.name][why] += 1
                if args.failed_only and r.success:
                    continue
                print(f"\n{task.name} trial {trial} (seed {r.seed}): {why}, {r.steps} steps, "
                      f"stages {r.subgoal_rate:.2f}, {r.retries} withdrawals" + (f"; {r.message}" if r.message else ""))
                for line in describe(loop.trace, loop.graph, names):
                    print(line)
                if args.sheets and r.frames:
                    path = write_sheet(Path(args.sheets) / f"{task.name}-trial{trial}.png", r.frames, args.every)
                    print(f"  sheet: {path}")
    finally:
        loop.close()
        goal_world.close()
    kinds = ["success", "stuck", "undone", "goal not seen", "budget", "error"]
    print(f"\n{'task':22s}" + "".join(f"{k:>15s}" for k in kinds))
    for name, c in tally.items():
        print(f"{name:22s}" + "".join(f"{c[k]:>15d}" for k in kinds))


if __name__ == "__main__":
    main()
