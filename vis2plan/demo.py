"""``vis2plan demo``: the whole pipeline on freshly generated play data, ending in ``report.html``.

Each stage is one of the toolkit's commands, run only if the run directory does not already hold
its output, so a rerun after an interruption continues where the last one stopped (and says so).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable

from vis2plan.rundir import DOMAIN, PLAY, RunDir, RunError, plan_files


@dataclass(frozen=True)
class DemoProfile:
    world: str = "kitchen"  # a registered world (sim.world.WORLDS)
    episodes: int = 40
    seed: int = 0
    predictor_steps: int = 1500
    reach_steps: int = 3000
    policy_steps: int = 8000
    #: one network, not the recipe's ensemble of three (which triples the policy's training time):
    #: the demo shows the pipeline at work, the benchmarks measure the recipe
    policy_ensemble: int = 1
    trials: int = 3
    workers: int = 2


PROFILES = {
    "default": DemoProfile(),  # about 15 minutes on 2 cores
    "quick": DemoProfile(episodes=10, predictor_steps=400, reach_steps=800, policy_steps=1200, trials=1),
}

def export_task(tasks: dict) -> str:
    """The task whose goal the PDDL files are exported for: the world's first long one (the
    kitchen's stove_pan_bowl), else its first."""
    return next((n for n, t in tasks.items() if t.horizon == "long"), next(iter(tasks)))


def _task_images(run: RunDir, world_name: str, task_name: str, seed: int) -> tuple[Path, Path]:
    """The task's initial scene and its final goal image (with segmentation files beside them)."""
    from pddl_out import write_image
    from sim.world import make_world

    init, goal = run.task_images(task_name)
    init.parent.mkdir(parents=True, exist_ok=True)
    if not (init.exists() and goal.exists()):
        world = make_world(world_name)
        obs = world.reset(seed)
        write_image(init, obs.agentview_image, obs.agentview_segmentation)
        g = world.goal_images(world.tasks[task_name], seed)[-1]  # privileged: the simulator stages the goal
        write_image(goal, g.rgb, g.segmentation)
        world.close()
    return init, goal


def run_demo(out: str | Path, profile: DemoProfile, say: Callable[[str], None] = print) -> Path:
    """Run (or continue) the demo in ``out``; returns the report's path."""
    from grounding.config import EvalConfig
    from sim.world import world_class
    from vis2plan.commands import run_command
    from vis2plan.errors import user_errors
    from vis2plan.report import build_report

    run = RunDir(out, create=True)
    timings = run.read_timings()
    run.update_config("demo", asdict(profile))
    world = world_class(profile.world)  # its description: the simulator starts where it is used
    tasks = world.tasks

    def stage(name: str, done: bool, calls: list[tuple[str, dict]] | Callable[[], None]) -> None:
        if done:
            say(f"[demo] {name}: reusing what {run.path} already holds")
            timings.setdefault(name, {"seconds": 0.0, "status": "reused"})
            timings[name]["status"] = "reused"
            return
        say(f"[demo] {name} ...")
        t0 = time.perf_counter()
        if callable(calls):
            calls()
        else:
            for command, settings in calls:  # the commands' own functions, with typed settings
                rc = run_command(command, **settings)
                if rc != 0:
                    raise RunError(f"the demo stopped at '{name}' (vis2plan {command} failed, exit {rc})")
        timings[name] = {"seconds": round(time.perf_counter() - t0, 2), "status": "ran"}
        run.write_timings(timings)

    play = run.path / PLAY
    r = str(run.path)
    stage("play", play.exists(), [("play", dict(world=profile.world, episodes=profile.episodes, seed=profile.seed,
                                                 workers=profile.workers, out=str(play)))])
    preview = run.dataset_preview_path
    if not preview.exists():
        from sim import PlayData, episode_preview

        preview.parent.mkdir(parents=True, exist_ok=True)
        with PlayData(play) as p:
            episode_preview(p, p.episodes[0], preview)
    stage("symbolize", run.graph_path.exists(),
          [("symbolize", dict(play=str(play), objects=list(world.task_objects), out=r, workers=profile.workers))])
    init, goal = _task_images(run, profile.world, export_task(tasks), profile.seed)
    stage("export", run.pddl_path(DOMAIN).exists(),
          [("export", dict(run=r, goal_image=str(goal), init=str(init), encoding="factored", explain=True))])
    stage("compare", run.compare_path.exists(),
          [("compare", dict(run=r, planners=["astar", "fast-downward", "fast-downward-opt", "pyperplan"],
                             encodings=["graph", "factored"]))])
    for module, steps in (("predictor", profile.predictor_steps), ("reachability", profile.reach_steps),
                          ("policy", profile.policy_steps)):
        extra = {"ensemble": profile.policy_ensemble} if module == "policy" else {}
        stage(f"train {module}", run.model_path(module).exists(),
              [("train", dict(run=r, what=[module], steps=steps, **extra))])

    def plans() -> None:
        for name in tasks:
            i, g = _task_images(run, profile.world, name, profile.seed)
            try:
                rc = run_command("plan", run=r, start=str(i), goal_image=str(g), out=str(i.parent))
            except user_errors() as e:  # one task without a plan does not stop the demo
                rc, why = 2, str(e).splitlines()[0] if str(e) else type(e).__name__
                say(f"[demo] no visual plan for {name}: {why}")
            if rc == 1:
                say(f"[demo] no visual plan for {name} (exit {rc})")

    stage("visual plans", all(plan_files(run.task_dir(n), "vis2plan")[1].exists() for n in tasks), plans)
    ev = EvalConfig()
    stage("closed-loop eval", run.eval_results(ev.method, ev.planner, ev.controller)[0].exists(),
          [("eval", dict(run=r, tasks="short,long", trials=profile.trials))])
    t0 = time.perf_counter()
    report = build_report(run)
    timings["report"] = {"seconds": round(time.perf_counter() - t0, 2), "status": "ran"}
    run.write_timings(timings)
    build_report(run)  # once more, with the report's own timing in it
    say(f"[demo] wrote {report}")
    return report


def profile_from(quick: bool, **overrides) -> DemoProfile:
    p = PROFILES["quick" if quick else "default"]
    return replace(p, **{k: v for k, v in overrides.items() if v is not None})
