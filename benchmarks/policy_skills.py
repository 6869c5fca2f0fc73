"""The learned policy sub-skill by sub-skill: how often it completes each sub-skill from the play's
own contexts when given that sub-skill's goal image, beside the scripted skill from the same contexts.

A context is where a sub-skill begins in recorded play (the simulator state stored with its first
frame); its goal image is the play's own frame at the end of the pause that follows it (a real
dataset image, as Vis2Plan's grounding hands the policy).  From each context the simulator is set
to the stored state and

  * ``scripted``: the world's scripted sub-skill runs once (the oracle's skill, one attempt);
  * ``learned``: the run's policy pursues the goal image (the closed loop's ``direct`` method, its
    retries and the world's short-task budget).

Either succeeds when the simulator's predicates show every object as the goal frame's ground truth
does (the sub-skill done and nothing else disturbed).  PRIVILEGED, simulator side: the contexts,
the goal frames' states and the judge come from ``gt/`` and the stored simulator states; the policy
sees what it sees in any trial.  Contexts are drawn per sub-skill with ``--seed``; give a play set
the policy was not trained on with ``--play`` (the same world) for held-out contexts.

    python benchmarks/policy_skills.py --run runs/bench-grounding [--contexts 10] [--workers 2]
    .venv-libero/bin/python benchmarks/policy_skills.py --world libero --play held-out.h5 --json out.json
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


@dataclass(frozen=True)
class Context:
    """Where sub-skill ``skill`` begins in the play (frame ``start`` of ``episode``) and the frame
    ``goal`` that shows it done, at the end of the pause after it."""

    skill: str
    episode: str
    start: int
    goal: int


def contexts_of(skill_ids: np.ndarray, skills: list[str], episode: str) -> list[Context]:
    """Every sub-skill of one episode from its ``gt/skill`` column (-1 between sub-skills)."""
    s = np.asarray(skill_ids)
    edges = np.flatnonzero(np.diff(s)) + 1
    starts = np.r_[0, edges]
    ends = np.r_[edges, len(s)]
    runs = [(int(a), int(b), int(s[a])) for a, b in zip(starts, ends)]
    out = []
    for i, (a, b, k) in enumerate(runs):
        if k < 0:
            continue
        # the pause after the sub-skill, up to the next sub-skill (or the episode's end)
        nxt = next((r for r in runs[i + 1:] if r[2] >= 0), None)
        goal = (nxt[0] if nxt else len(s)) - 1
        if goal >= b:  # one with no pause after it (the episode's end, the next begun) shows no rest
            out.append(Context(skills[k], episode, a, goal))
    return out


def draw_contexts(play, per_skill: int, seed: int) -> dict[str, list[Context]]:
    """Up to ``per_skill`` contexts of every sub-skill of ``play``, drawn with ``seed``."""
    gt0 = play.ground_truth(play.episodes[0])
    every: dict[str, list[Context]] = {s: [] for s in gt0.skills}
    for ep in play.episodes:
        for c in contexts_of(play.ground_truth(ep).skill, gt0.skills, ep):
            every[c.skill].append(c)
    rng = np.random.default_rng(seed)
    return {s: [cs[i] for i in sorted(rng.choice(len(cs), min(per_skill, len(cs)), replace=False))]
            for s, cs in every.items()}


# ----------------------------------------------------------------------------- worker processes
_W: dict = {}


def _init(run: str, play_path: str, cfg, sheets: tuple | None = None) -> None:
    """A worker's closed loop and play; ``sheets``: (folder, steps between frames) for the contact
    sheets of the learned policy's failed contexts, or None."""
    import torch

    from sim import PlayData
    from vis2plan.context import RunContext

    torch.set_num_threads(1)
    _W["loop"] = RunContext(run).closed_loop("direct", "learned", cfg.planner, cfg=cfg)
    _W["play"] = PlayData(play_path)
    _W["sheets"] = sheets
    _W["loop"].record_every = sheets[1] if sheets else 0


def _one(job: tuple) -> dict:
    """One context: the scripted sub-skill's and the learned policy's outcome."""
    from grounding.closed_loop import trial_seed
    from sim.task import make_task, satisfied
    from sim.world import GoalImage

    c, index, k, seed = job
    loop, play = _W["loop"], _W["play"]
    env = loop.env
    gt = play.ground_truth(c.episode)
    target = gt.state_names(c.goal)
    start = play.states(c.episode, slice(c.start, c.start + 1))[0]
    s = trial_seed(seed, index, k)
    env.reset(s)
    env.set_state(start)
    rng = np.random.default_rng(s)
    for a in env.oracle_actions(target, rng):
        env.apply_action(a)
    scripted = satisfied(env, target)
    rgb = play.image(c.episode, c.goal)
    seg = play.segmentation(c.episode, slice(c.goal, c.goal + 1))[0]
    task = make_task(c.skill, "short", f"{c.skill} from {c.episode} frame {c.start}", target)
    try:
        r = loop.run(task, s, [GoalImage(rgb, seg, target)], start=start)
        learned, steps, note = r.success, r.steps, r.message
        if _W.get("sheets") and not learned:  # what the policy did, beside the goal it was given
            from common import write_sheet

            folder, every = _W["sheets"]
            write_sheet(Path(folder) / f"{c.skill}-{c.episode}-{c.start}.png", r.frames, every,
                        first=(rgb, f"goal {c.episode}:{c.goal}"))
    except Exception as e:  # a goal frame the labeller maps to no state: a failed context, said why
        learned, steps, note = False, 0, str(e).splitlines()[0]
    return {"skill": c.skill, "episode": c.episode, "start": c.start, "goal": c.goal,
            "scripted": bool(scripted), "learned": bool(learned), "steps": int(steps), "note": note}


def run_contexts(run: str, play_path: str, cfg, jobs: list, workers: int, progress=None,
                 sheets: tuple | None = None) -> list[dict]:
    from executor import LocalExecutor

    ex = LocalExecutor(workers)
    out = []
    if ex.runs_here(len(jobs)):
        _init(run, play_path, cfg, sheets)
        results = map(_one, jobs)
    else:
        results = ex.map(_one, jobs, _init, (run, play_path, cfg, sheets))
    for r in results:
        out.append(r)
        if progress:
            progress(r)
    return out


def table(results: list[dict], skills: list[str]) -> dict:
    """Per sub-skill: contexts, scripted and learned success rates; and their means."""
    rows = {}
    for s in skills:
        rs = [r for r in results if r["skill"] == s]
        if rs:
            rows[s] = {"contexts": len(rs), "scripted": float(np.mean([r["scripted"] for r in rs])),
                       "learned": float(np.mean([r["learned"] for r in rs]))}
    mean = {k: float(np.mean([v[k] for v in rows.values()])) for k in ("scripted", "learned")} if rows else {}
    return {"skills": rows, "mean": mean}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="kitchen", help="the world of the benchmark run (kitchen, libero)")
    ap.add_argument("--run", default=None, help="a trained run (default: the world's benchmark run)")
    ap.add_argument("--play", default=None, help="play to draw the contexts from (default: the run's own, "
                                                 "which the policy was trained on)")
    ap.add_argument("--contexts", type=int, default=10, help="contexts per sub-skill (default 10)")
    ap.add_argument("--seed", type=int, default=3000, help="draws the contexts and the trials' seeds")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", metavar="FILE", help="also write the table and every context's outcome")
    ap.add_argument("--sheets", default=None, metavar="DIR",
                    help="write each context the learned policy failed as a contact sheet, the goal image first: "
                         "DIR/<sub-skill>-<episode>-<frame>.png")
    ap.add_argument("--every", type=int, default=40, help="with --sheets: steps between its frames (default 40)")
    ap.add_argument("--skills", default=None, help="comma-separated sub-skills to run (default all)")
    ap.add_argument("--stall-after", type=int, default=None, metavar="STEPS",
                    help="the closed loop's stall rule (vis2plan eval --stall-after; default the world's): "
                         "part of the result's recipe")
    ap.add_argument("--carry", type=float, default=None, metavar="M",
                    help="metres of a position chunk's lag carried into the next (vis2plan eval --carry; default "
                         "the world's): part of the result's recipe")
    ap.add_argument("--workspace", type=float, default=None, metavar="M",
                    help="keep the policy's position targets inside the play's hand positions grown by M metres "
                         "(vis2plan eval --workspace; default unbounded): part of the result's recipe")
    args = ap.parse_args()
    if args.workspace is not None and args.workspace < 0:
        ap.error(f"--workspace must be at least 0 metres, not {args.workspace:g}")
    from sim import PlayData, PlayDataError
    from vis2plan.context import RunContext
    from vis2plan.rundir import RunDir, RunError

    from common import default_run

    run = args.run or default_run(args.world)
    try:
        rd = RunDir(run)
        if not rd.model_path("policy").exists():
            raise RunError(f"{run} has no trained policy (vis2plan train {run} --what policy)")
        play_path = args.play or str(rd.play_path())
        with PlayData(play_path) as play:
            drawn = draw_contexts(play, args.contexts, args.seed)
    except (RunError, PlayDataError) as e:
        raise SystemExit(f"error: {e}") from None
    if args.every < 1:
        ap.error(f"--every must be at least 1, not {args.every}")
    from dataclasses import replace

    default = RunContext(run).eval_config()
    cfg = replace(default, **{k: v for k, v in (("stall_after", args.stall_after), ("carry_m", args.carry),
                                                               ("workspace_m", args.workspace))
                              if v is not None})
    skills = list(drawn)
    # a context's trial seed is its place in the whole table, whichever sub-skills are run
    jobs = [(c, i, k, args.seed) for i, s in enumerate(skills) for k, c in enumerate(drawn[s])]
    if args.skills:
        chosen = [s.strip() for s in args.skills.split(",") if s.strip()]
        unknown = [s for s in chosen if s not in skills]
        if unknown:
            ap.error(f"unknown sub-skill {unknown[0]!r}; the play's are {', '.join(skills)}")
        skills = [s for s in skills if s in chosen]
        jobs = [j for j in jobs if j[0].skill in chosen]
    print(f"{len(jobs)} contexts from {play_path} ({args.contexts} per sub-skill at most), run {run}", flush=True)
    t0 = time.perf_counter()
    done = [0]

    def progress(r):
        done[0] += 1
        print(f"  [{done[0]}/{len(jobs)}] {r['skill']:15s} {r['episode']}:{r['start']:<5d} "
              f"scripted {'ok' if r['scripted'] else '--'}  learned {'ok' if r['learned'] else '--'} "
              f"({r['steps']} steps){'  ' + r['note'] if r['note'] else ''}", flush=True)

    if args.sheets:
        Path(args.sheets).mkdir(parents=True, exist_ok=True)
    results = run_contexts(run, play_path, cfg, jobs, args.workers, progress,
                           (str(Path(args.sheets).resolve()), args.every) if args.sheets else None)
    dt = time.perf_counter() - t0
    t = table(results, skills)
    print(f"\nsub-skill        contexts  scripted  learned   ({dt:.0f} s, {args.workers} workers)")
    for s, row in t["skills"].items():
        print(f"{s:15s}  {row['contexts']:8d}  {row['scripted']:8.2f}  {row['learned']:7.2f}")
    if t["mean"]:
        print(f"{'mean':15s}  {'':8s}  {t['mean']['scripted']:8.2f}  {t['mean']['learned']:7.2f}")
    if args.json:
        from common import about, record, write_json

        policy = about(run, args.world)
        # the loop's settings, beside the policy's
        for flag, key in (("--stall-after", "stall_after"), ("--carry", "carry_m"), ("--workspace", "workspace_m")):
            if getattr(cfg, key) != getattr(default, key):
                policy["recipe"] = f"{policy['recipe']} {flag} {getattr(cfg, key):g}".strip()
        write_json(args.json, record(benchmark="policy_skills", **policy, settings=vars(args),
                                     table=t, contexts=results, seconds=dt))
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
