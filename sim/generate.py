"""Generate a ``play.h5`` of scripted play: the sim stage's public entry point."""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from sim.episode import EpisodeFailed
from sim.play_config import OperatorConfig, PlayConfig
from sim.playdata import PlayDataError, PlayWriter, pack_episode

MAX_ATTEMPTS = 25  # per episode, before generation gives up


def episode_seed(seed: int, index: int, attempt: int) -> int:
    """Seed of attempt ``attempt`` at episode ``index``: independent of the worker count."""
    return int(np.random.SeedSequence([seed, index, attempt]).generate_state(1)[0])


_worker_op = None  # this process's world's play operator (World.play_operator)


def _worker_init(world: str, image_size: int, operator: OperatorConfig) -> None:
    global _worker_op
    from sim.world import make_world

    _worker_op = make_world(world, image_size=image_size).play_operator(operator)


def _make_episode(args: tuple[int, int]) -> tuple[int, dict, int, list[str]]:
    """Record episode ``index``, drawing new seeds until one succeeds: (index, its arrays with the
    image streams packed for the writer, its seed, the failures)."""
    seed, index = args
    failures = []
    for attempt in range(MAX_ATTEMPTS):
        s = episode_seed(seed, index, attempt)
        try:
            ep = _worker_op.episode(s)
        except EpisodeFailed as e:
            failures.append(e.reason)
            continue
        return index, pack_episode(ep.arrays()), ep.seed, failures
    raise RuntimeError(f"episode {index}: {MAX_ATTEMPTS} attempts failed (last: {failures[-1]})")


def iter_episodes(cfg: PlayConfig, executor=None) -> Iterator[tuple[int, dict, int, list[str]]]:
    """Episodes in index order, recorded by ``executor`` (an :class:`executor.Executor`; None:
    ``cfg.workers`` local processes). An episode is a unit: a pure function of (seed, index)."""
    from executor import LocalExecutor

    jobs = [(cfg.seed, i) for i in range(cfg.episodes)]
    ex = executor or LocalExecutor(cfg.workers)
    yield from ex.map(_make_episode, jobs, _worker_init, (cfg.world, cfg.image_size, cfg.operator))


def generate_play(cfg: PlayConfig, out: str | os.PathLike,
                  progress: Callable[[int, int], None] | None = None, executor=None) -> dict:
    """Write ``cfg.episodes`` episodes of scripted play to ``out`` (atomically), recorded by
    ``executor`` (None: ``cfg.workers`` local processes; the file does not depend on it).

    Returns a summary: frames written, failed attempts discarded and their reasons.
    """
    if cfg.episodes < 1:
        raise PlayDataError(f"--episodes must be at least 1, got {cfg.episodes}")
    from sim.world import check_available, world_class

    out = Path(out)
    world = world_class(cfg.world)  # its description only: the simulator starts in the workers
    check_available(cfg.world)
    env_args = {"image_size": cfg.image_size, "control_hz": getattr(world, "control_hz", 10), "seed": cfg.seed,
                "operator": asdict(cfg.operator), "objects": list(world.task_objects), "world": cfg.world}
    discarded: list[str] = []
    frames = 0
    with PlayWriter(out, world.env_name, env_args, dict(world.segmentation_ids),
                    {o: list(world.object_state_names[o]) for o in world.task_objects}, list(world.skills)) as w:
        for done, (index, arrays, seed, failures) in enumerate(iter_episodes(cfg, executor), 1):
            w.add_episode(arrays, seed)
            n = len(arrays["actions"])
            frames += n
            discarded += failures
            if progress:
                progress(done, n)
    return {"path": str(out), "episodes": cfg.episodes, "frames": frames,
            "discarded": len(discarded), "discard_reasons": discarded}
