"""``vis2plan demo``: the whole pipeline on freshly generated play data, ending in ``report.html``.

Each stage is one of the toolkit's commands, run only if the run directory does not already hold
its output, so a rerun after an interruption continues where the last one stopped (and says so).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable

from vis2plan.rundir import RunDir, RunError, atomic_write


@dataclass(frozen=True)
class DemoProfile:
    episodes: int = 40
    seed: int = 0
    predictor_steps: int = 1500
    reach_steps: int = 3000
    policy_steps: int = 8000
    trials: int = 3
    workers: int = 2


PROFILES = {
    "default": DemoProfile(),  # about 15 minutes on 2 cores
    "quick": DemoProfile(episodes=10, predictor_steps=400, reach_steps=800, policy_steps=1200, trials=1),
}

EXPORT_TASK = "stove_pan_bowl"  # the long task whose goal the PDDL files are exported for


def _task_images(run: RunDir, task_name: str, seed: int) -> tuple[Path, Path]:
    """The task's initial scene and its final goal image (with segmentation files beside them)."""
    from pddl_out import write_image
    from sim.world import make_world

    d = run.plans / "tasks" / task_name
    d.mkdir(parents=True, exist_ok=True)
    init, goal = d / "init.png", d / "goal.png"
    if not (init.exists() and goal.exists()):
        world = make_world("kitchen")
        obs = world.reset(seed)
        write_image(init, obs.agentview_image, obs.agentview_segmentation)
        g = world.goal_images(world.tasks[task_name], seed)[-1]  # privileged: the simulator stages the goal
        write_image(goal, g.rgb, g.segmentation)
        world.close()
    return init, goal


def run_demo(out: str | Path, profile: DemoProfile, say: Callable[[str], None] = print) -> Path:
    """Run (or continue) the demo in ``out``; returns the report's path."""
    from sim import TASKS
    from vis2plan.commands import run_command
    from vis2plan.errors import user_errors
    from vis2plan.report import build_report

    run = RunDir(out, create=True)
    timings_path = run.path / "timings.json"
    timings = json.loads(timings_path.read_text()) if timings_path.exists() else {}
    run.update_config("demo", asdict(profile))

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
        atomic_write(timings_path, json.dumps(timings, indent=1))

    play = run.path / "play.h5"
    r = str(run.path)
    stage("play", play.exists(), [("play", dict(episodes=profile.episodes, seed=profile.seed,
                                                 workers=profile.workers, out=str(play)))])
    preview = run.path / "report" / "dataset.png"
    if not preview.exists():
        from sim import PlayData, episode_preview

        preview.parent.mkdir(parents=True, exist_ok=True)
        with PlayData(play) as p:
            episode_preview(p, p.episodes[0], preview)
    stage("symbolize", (run.symbols / "graph.json").exists(),
          [("symbolize", dict(play=str(play), objects=["bowl", "pan", "stove"], out=r, workers=profile.workers))])
    init, goal = _task_images(run, EXPORT_TASK, profile.seed)
    stage("export", (run.pddl / "domain.pddl").exists(),
          [("export", dict(run=r, goal_image=str(goal), init=str(init), encoding="factored", explain=True))])
    stage("compare", (run.plans / "compare.json").exists(),
          [("compare", dict(run=r, planners=["astar", "fast-downward", "fast-downward-opt", "pyperplan"],
                             encodings=["graph", "factored"]))])
    for module, steps in (("predictor", profile.predictor_steps), ("reachability", profile.reach_steps),
                          ("policy", profile.policy_steps)):
        stage(f"train {module}", run.model_path(module).exists(),
              [("train", dict(run=r, what=[module], steps=steps))])

    def plans() -> None:
        for name in TASKS:
            i, g = _task_images(run, name, profile.seed)
            try:
                rc = run_command("plan", run=r, start=str(i), goal_image=str(g), out=str(i.parent))
            except user_errors() as e:  # one task without a plan does not stop the demo
                rc, why = 2, str(e).splitlines()[0] if str(e) else type(e).__name__
                say(f"[demo] no visual plan for {name}: {why}")
            if rc == 1:
                say(f"[demo] no visual plan for {name} (exit {rc})")

    stage("visual plans", all((run.plans / "tasks" / n / "plan_vis2plan.png").exists() for n in TASKS), plans)
    stage("closed-loop eval", (run.eval / "results_vis2plan_astar_learned.json").exists(),
          [("eval", dict(run=r, tasks="short,long", trials=profile.trials))])
    t0 = time.perf_counter()
    report = build_report(run)
    timings["report"] = {"seconds": round(time.perf_counter() - t0, 2), "status": "ran"}
    atomic_write(timings_path, json.dumps(timings, indent=1))
    build_report(run)  # once more, with the report's own timing in it
    say(f"[demo] wrote {report}")
    return report


def profile_from(quick: bool, **overrides) -> DemoProfile:
    p = PROFILES["quick" if quick else "default"]
    return replace(p, **{k: v for k, v in overrides.items() if v is not None})
