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
    #: the profile's name (PROFILES); the report words its notice on what the figures can show by it
    name: str = "default"
    world: str = "kitchen"  # a registered world (sim.world.WORLDS)
    episodes: int = 40
    seed: int = 0
    predictor_steps: int = 1500
    reach_steps: int = 2000
    #: the policy as the recipe trains it (a frozen encoder, then heads on its cached features), but
    #: smaller: fewer encoder and head steps, fewer cached views and one network, not the recipe's
    #: ensemble of three. The demo shows the pipeline at work; the benchmarks measure the recipe
    policy_encoder_steps: int = 2000
    policy_steps: int = 6000
    policy_views: int = 4
    policy_ensemble: int = 1
    trials: int = 3
    workers: int = 2


PROFILES = {
    "default": DemoProfile(),  # 11 minutes (651 s) on the README's 2-core machine, 2026-12-22
    "quick": DemoProfile(name="quick", episodes=10, predictor_steps=400, reach_steps=800, policy_encoder_steps=400,
                         policy_steps=1200, trials=1),
}

#: seconds a stage takes, as fixed + per_unit x its units (see :func:`stage_units`): least squares
#: over the stages' times of three demos run one after the other on the machine the README names
#: (2-core AMD EPYC, otherwise idle, 2026-12-21): `--quick` (355 s in all), `--quick --episodes 20
#: --steps 1000 --trials 2` (450 s) and `make demo` (1264 s). Scaled by the predictor's speed, it put
#: each of the three totals within 11% of what it took (+11%, -9%, +3%).
STAGE_COSTS = {
    "train predictor": (-0.66, 0.0643),  # per training step
    "train reachability": (11.8, 0.0965),
    # per end-to-end step of the encoder, a head step counted as HEAD_STEP of one (heads 0.008 s a
    # step with 2 threads); the fixed part (data, the cached views' features) from `make demo` of
    # 2026-12-22: 251 s on a machine 1.32 times as fast as the one these costs are in
    "train policy": (144.0, 0.0687),
    "visual plans": (11.2, 0.0532),  # per play episode: the dataset images a plan searches
    "oracle eval (privileged)": (6.84, 1.22),  # per trial and worker
    "closed-loop eval": (17.5, 2.57),
    "report": (0.1, 0.0),
}


#: a head step's cost on the frozen features, in end-to-end steps
HEAD_STEP = 0.12


def stage_units(profile: DemoProfile, n_tasks: int) -> dict[str, float]:
    """What each stage's time grows with: training steps (members trained side by side share the
    cores), play episodes (the dataset images a visual plan searches) and trials per worker."""
    trials = profile.trials * n_tasks / max(1, profile.workers)
    return {"train predictor": profile.predictor_steps, "train reachability": profile.reach_steps,
            "train policy": profile.policy_encoder_steps + HEAD_STEP * profile.policy_steps * profile.policy_ensemble,
            "visual plans": profile.episodes,
            "oracle eval (privileged)": trials, "closed-loop eval": trials, "report": 1}


def expected_total(profile: DemoProfile, n_tasks: int, timings: dict) -> tuple[float, float, float]:
    """``(total, left, speed)``: the demo's expected seconds in all and still to go, once the
    predictor has trained. The stages that ran count as they took; the rest as :data:`STAGE_COSTS`
    says, scaled by this machine's speed: the predictor's measured time against its estimate."""
    units = stage_units(profile, n_tasks)

    def cost(name: str) -> float:
        fixed, per_unit = STAGE_COSTS[name]
        return fixed + per_unit * units[name]

    speed = cost("train predictor") / max(timings["train predictor"]["seconds"], 1e-3)
    left = sum(cost(n) for n in STAGE_COSTS if timings.get(n, {}).get("status") != "ran") / speed
    done = sum(v.get("seconds", 0.0) for v in timings.values() if v.get("status") == "ran")
    return done + left, left, speed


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
        extra = (dict(ensemble=profile.policy_ensemble, encoder_steps=profile.policy_encoder_steps,
                      feature_views=profile.policy_views) if module == "policy" else {})
        stage(f"train {module}", run.model_path(module).exists(),
              [("train", dict(run=r, what=[module], steps=steps, **extra))])
        if module == "predictor" and timings[f"train {module}"]["status"] == "ran":
            total, left, speed = expected_total(profile, len(tasks), timings)
            say(f"[demo] expected total: about {total / 60:.0f} min, {left / 60:.0f} min from now (this machine "
                f"trained the predictor at {speed:.2f}x the speed of the README's, where the stages were timed)")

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
    # privileged and labelled as such: the scripted controller follows the same visual plans, so the
    # report shows whether the planning side works even where a small policy fails (run first, so
    # that config.toml's [eval] keeps the learned evaluation's settings)
    stage("oracle eval (privileged)", run.eval_results(ev.method, ev.planner, "oracle")[0].exists(),
          [("eval", dict(run=r, tasks="short,long", trials=profile.trials, policy="oracle",
                         workers=profile.workers))])
    stage("closed-loop eval", run.eval_results(ev.method, ev.planner, ev.controller)[0].exists(),
          [("eval", dict(run=r, tasks="short,long", trials=profile.trials, workers=profile.workers))])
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
