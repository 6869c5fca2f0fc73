"""Shared set-up of the grounding benchmarks: a trained run on a play set no test uses.

``trained_run(path)`` reuses what ``path`` already holds (play data, symbols, models) and makes the
rest with the toolkit's own commands, so a second benchmark run costs nothing extra. The default run
is refused, not silently reused, when its play data has another number of episodes (one made by an
earlier version); a run passed with ``--run`` is used as it is.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from vis2plan.commands import run_command
from vis2plan.rundir import PLAY, RunDir

DEFAULT_RUN = "runs/bench-grounding"
#: play episodes of the benchmark run: long tasks need the rarely reached scenes more often than
#: 40 episodes show them (the measured figures are in the README's Benchmarks section)
BENCH_EPISODES = 120
#: the benchmark run of each world: (run, play episodes, play seed).  LIBERO's 120 episodes at
#: 20 Hz are 255 k frames (3.5 h of play; the kitchen's are 141 k at 10 Hz)
BENCH_RUNS = {"kitchen": (DEFAULT_RUN, BENCH_EPISODES, 9301),
              "libero": ("runs/bench-libero-grounding", 120, 9411)}


def default_run(world: str = "kitchen") -> str:
    return BENCH_RUNS[world][0]


def trained_run(path: str = DEFAULT_RUN, episodes: int | None = None, seed: int | None = None,
                world: str = "kitchen") -> RunDir:
    default, n, s = BENCH_RUNS[world]
    episodes = n if episodes is None else episodes
    seed = s if seed is None else seed
    run = Path(path)
    play = run / PLAY
    if not play.exists():
        # a run directory before anything is in it: symbolize refuses a folder of other files
        RunDir(run, create=True).update_config("benchmark", {"play_episodes": episodes, "play_seed": seed,
                                                             "world": world})
        assert run_command("play", world=world, episodes=episodes, seed=seed, workers=2, out=str(play)) == 0
    elif run == Path(default):
        from sim import PlayData

        with PlayData(play) as p:
            held = len(p)
        if held != episodes:
            raise SystemExit(f"{play} holds {held} play episodes, the benchmarks make it from {episodes}: "
                             f"remove {run} to make it again, or rename it and pass --run to use it as it is")
    rd = RunDir(run)
    if not rd.graph_path.exists():
        from sim import world_class

        objects = list(world_class(world).task_objects)
        assert run_command("symbolize", play=str(play), objects=objects, out=str(run)) == 0
    if not rd.model_path("reachability").exists() or not rd.model_path("predictor").exists():
        assert run_command("train", run=str(run)) == 0
    return rd


def node_ground_truth(graph, play) -> dict[str, tuple]:
    """Each node's ground-truth state combination: the most common one at its keyframes."""
    votes: dict[str, dict[tuple, int]] = {}
    for k in graph.keyframes:
        gt = tuple(play.ground_truth(k.episode).object_states[k.t])
        votes.setdefault(k.node, {}).setdefault(gt, 0)
        votes[k.node][gt] += 1
    return {n: max(v, key=v.get) for n, v in votes.items()}


def queries(graph, index, held_out: set[str], n: int, seed: int):
    """(start keyframe, goal node, horizon) from held-out episodes: 'short' goals differ from the
    start in one object, 'long' goals in two or more; every goal is reachable in the graph."""
    rng = np.random.default_rng(seed)
    starts = [k for k in graph.keyframes if k.episode in held_out]
    rng.shuffle(starts)
    out = {"short": [], "long": []}
    for k in starts:
        a = graph.node(k.node).state
        reach = index.reachable(index.index[k.node])
        for horizon in ("short", "long"):
            if len(out[horizon]) >= n:
                continue
            opts = []
            for j in reach:
                b = graph.nodes[j].state
                d = sum(a[o] != b[o] for o in a)
                if (horizon == "short" and d == 1) or (horizon == "long" and d >= 2):
                    opts.append(graph.nodes[j].id)
            if opts:
                out[horizon].append((k, opts[int(rng.integers(len(opts)))]))
        if all(len(v) >= n for v in out.values()):
            break
    return out


def environment_note() -> str:
    return f"{os.cpu_count()} CPU cores visible"


def held_out_setup(run: RunDir):
    """``(graph, models, held-out episodes, frame store)`` of a trained run: the planning
    benchmarks query only episodes the reachability network never trained on."""
    from vis2plan.context import RunContext

    ctx = RunContext(run)
    models = ctx.models
    return ctx.graph, models, set(models.metrics["reachability"]["val_episodes"]), ctx.frame_store()
