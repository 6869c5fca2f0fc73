"""Generate a ``play.h5`` of scripted play: the sim stage's public entry point.

Each episode is kept as it is finished in ``.OUT.parts/<digest>/`` (the digest covers the
settings and the simulator side's code), so an interrupted recording, run again with the same
settings, resumes where it stopped: LIBERO's 120 benchmark episodes are more than an hour of
recording on 2 cores.  The file is assembled from the parts (their compressed chunks copied as
they are) and renamed into place when every episode is there.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from sim.episode import EpisodeFailed
from sim.play_config import OperatorConfig, PlayConfig
from sim.playdata import PlayDataError, PlayWriter, check_writable, join_play, pack_episode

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


def iter_episodes(cfg: PlayConfig, executor=None, indices=None) -> Iterator[tuple[int, dict, int, list[str]]]:
    """Episodes ``indices`` (default: all of ``cfg``) in order, recorded by ``executor`` (an
    :class:`executor.Executor`; None: ``cfg.workers`` local processes). An episode is a unit: a
    pure function of (seed, index)."""
    from executor import LocalExecutor

    indices = range(cfg.episodes) if indices is None else indices
    jobs = [(cfg.seed, i) for i in indices]
    ex = executor or LocalExecutor(cfg.workers)
    yield from ex.map(_make_episode, jobs, _worker_init, (cfg.world, cfg.image_size, cfg.operator))


#: the simulator side's code: episodes kept by another version are recorded again
CODE_HASH = hashlib.sha1(b"".join(f.read_bytes() for f in sorted(Path(__file__).parent.rglob("*.py")))).hexdigest()[:10]


def parts_dir(out: Path, labels: dict) -> Path:
    """Where ``out``'s finished episodes wait: one folder per digest of what decides them."""
    digest = hashlib.sha1(json.dumps({**labels, "code": CODE_HASH}, sort_keys=True, default=str).encode())
    return out.parent / f".{out.name}.parts" / digest.hexdigest()[:16]


def generate_play(cfg: PlayConfig, out: str | os.PathLike,
                  progress: Callable[[int, int], None] | None = None, executor=None) -> dict:
    """Write ``cfg.episodes`` episodes of scripted play to ``out`` (atomically), recorded by
    ``executor`` (None: ``cfg.workers`` local processes; the file does not depend on it).  Episodes
    kept by an interrupted run with the same settings are taken as they are (``progress`` is
    called for them too).

    Returns a summary: frames written, failed attempts discarded and their reasons, episodes resumed.
    """
    if cfg.episodes < 1:
        raise PlayDataError(f"--episodes must be at least 1, got {cfg.episodes}")
    from sim.world import check_available, world_class

    out = check_writable(out)
    world = world_class(cfg.world)  # its description only: the simulator starts in the workers
    check_available(cfg.world)
    env_args = {"image_size": cfg.image_size, "control_hz": getattr(world, "control_hz", 10), "seed": cfg.seed,
                "operator": asdict(cfg.operator), "objects": list(world.task_objects), "world": cfg.world}
    header = (world.env_name, env_args, dict(world.segmentation_ids),
              {o: list(world.object_state_names[o]) for o in world.task_objects}, list(world.skills))
    # the episode count is left out: episode i is the same whatever the total
    parts = parts_dir(out, {"header": header})
    parts.mkdir(parents=True, exist_ok=True)
    part = [parts / f"demo_{i}.h5" for i in range(cfg.episodes)]
    discarded: list[str] = []
    frames = done = 0

    def counted(path: Path) -> None:
        nonlocal frames, done
        import h5py

        with h5py.File(path, "r") as f:
            n = int(f["data/demo_0"].attrs["num_samples"])
            discarded.extend(json.loads(f["data"].attrs["discarded"]))
        frames += n
        done += 1
        if progress:
            progress(done, n)

    todo = [i for i, p in enumerate(part) if not p.exists()]
    for p in part:
        if p.exists():
            counted(p)
    resumed, resumed_frames = done, frames
    for i, arrays, seed, failures in (iter_episodes(cfg, executor, todo) if todo else ()):
        with PlayWriter(part[i], *header) as w:  # written whole or not at all
            w.add_episode(arrays, seed)
            w.set_attr("discarded", json.dumps(failures))
        counted(part[i])
    join_play(part, out, drop_attrs=("discarded",))
    shutil.rmtree(parts.parent, ignore_errors=True)
    return {"path": str(out), "episodes": cfg.episodes, "frames": frames,
            "discarded": len(discarded), "discard_reasons": discarded, "resumed": resumed,
            "resumed_frames": resumed_frames}
