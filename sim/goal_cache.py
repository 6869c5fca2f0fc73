"""PRIVILEGED, simulator side: a trial's goal images kept on disk, staged once for every method.

Staging a goal runs the scripted skills from the trial's initial scene (a long LIBERO task: three
sub-skills, about as long as the oracle's whole trial), and every row of a success table stages
the same goals for the same trials.  The photos depend only on the world, its image size, the
task's subgoals, the trial's seed and the simulator side's code, which the file name's key
fingerprints: a change to a skill stages afresh.  A goal that could not be staged is kept too (its
one-line reason), so that every row fails that trial for the same reason.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sys
from pathlib import Path

import numpy as np

from sim.files import replacing
from sim.world import GoalImage, GoalStagingError

_SOURCES: dict[str, str] = {}


def _source_digest(world) -> str:
    """A digest of the world package's code (its skills, tasks, scene) and of the shared task and
    world definitions."""
    pkg = Path(sys.modules[type(world).__module__].__file__).parent
    key = str(pkg)
    if key not in _SOURCES:
        h = hashlib.sha1()
        shared = [Path(__file__).parent / n for n in ("task.py", "world.py")]
        for f in sorted(pkg.glob("*.py")) + shared:
            h.update(f.name.encode())
            h.update(f.read_bytes())
        _SOURCES[key] = h.hexdigest()
    return _SOURCES[key]


def goal_key(world, task, seed: int) -> str:
    """The cache's name for the goals of ``task`` from trial seed ``seed`` in ``world``."""
    h = hashlib.sha1(json.dumps([type(world).__name__, getattr(world, "image_size", None),
                                 [sorted(sg) for sg in task.subgoals], int(seed), _source_digest(world)],
                                default=str).encode()).hexdigest()[:16]
    return f"{task.name}-{int(seed)}-{h}"


def cached_goal_images(world, task, seed: int, cache: Path | str | None) -> list[GoalImage]:
    """``world.goal_images(task, seed)``, read from ``cache`` if staged before (None: no cache)."""
    if cache is None:
        return world.goal_images(task, seed)
    path = Path(cache) / f"{goal_key(world, task, seed)}.npz"
    if path.exists():
        with np.load(path) as z:
            if "error" in z:
                raise GoalStagingError(str(z["error"]))
            states = json.loads(str(z["states"]))
            return [GoalImage(rgb, seg, st) for rgb, seg, st in zip(z["rgb"], z["segmentation"], states)]
    path.parent.mkdir(parents=True, exist_ok=True)
    # trials in parallel, on several machines sharing the folder: the last rename wins
    tmp = f".{path.name}.{socket.gethostname()}-{os.getpid()}.tmp.npz"
    try:
        goals = world.goal_images(task, seed)
    except GoalStagingError as e:
        with replacing(path, tmp) as t:
            np.savez(t, error=np.array(str(e)))
        raise
    with replacing(path, tmp) as t:
        np.savez_compressed(t, rgb=np.stack([g.rgb for g in goals]), segmentation=np.stack([g.segmentation for g in goals]),
                            states=np.array(json.dumps([g.sim_state for g in goals])))
    return goals
