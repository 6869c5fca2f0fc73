"""Import a robomimic-layout dataset that stores simulator states as ``play.h5``.

LIBERO's datasets and Mimicplay's play data carry MuJoCo ``states`` but no segmentation, and their
images are upside down at whatever size they were recorded.  The import replays every stored
state in the world's own simulator (no physics steps: the state is set, never integrated) and
renders the scene camera, its instance segmentation and the world's further streams (LIBERO's
eye-in-hand camera) at the chosen size, as LIBERO's maintainers advise for new observations.  The
file's actions are kept as they are; proprioception comes from the replayed state, and a file's
own recorded end-effector positions are compared with it, so states of another scene (or of a
differently built model) are refused rather than imported as nonsense.  ``gt/`` holds the world's
predicates at each state (evaluation only, as for generated play); the running sub-skill is not
known (``-1``).

The world must implement ``dataset_mismatch(attrs)`` (why a file is not of its scene, or None),
``set_state``, ``state_size``, ``observe`` and ``object_states``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import h5py
import numpy as np

from sim.episode import state_codes
from sim.playdata import PlayDataError, PlayWriter, check_writable, open_hdf5, pack_episode

#: the file's end-effector positions, by the names LIBERO and robomimic give them
SOURCE_EEF_POS = ("obs/ee_pos", "obs/robot0_eef_pos")
#: the file's scene camera, by the same two namings (only its size is read: frames are re-rendered)
SOURCE_IMAGE = ("obs/agentview_rgb", "obs/agentview_image")
#: how far (metres, median over an episode) the replayed gripper may be from the file's own record
EEF_TOLERANCE = 0.02


@dataclass
class SourceEpisode:
    name: str
    frames: int


def _first(group, keys) -> str | None:
    return next((k for k in keys if k in group), None)


def _demo_order(names) -> list[str]:
    demos = [n for n in names if n.startswith("demo_") and n[5:].isdigit()]
    return sorted(demos, key=lambda n: int(n[5:]))


def _attrs(data) -> dict:
    """``data``'s attributes as Python values (JSON strings decoded where they are JSON)."""
    out = {}
    for k, v in data.attrs.items():
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        if isinstance(v, str) and v[:1] in "{[":
            try:
                v = json.loads(v)
            except ValueError:
                pass
        out[k] = v
    return out


def inspect_source(path: str | os.PathLike, world_cls) -> tuple[dict, list[SourceEpisode], int | None]:
    """``(attrs, episodes, image size)`` of a file ``world_cls`` can import; one-line
    :class:`PlayDataError` naming what is wrong otherwise.  Reads no pixels and needs no simulator."""
    path = Path(path)
    with open_hdf5(path) as f:
        if "data" not in f or not isinstance(f["data"], h5py.Group):
            raise PlayDataError(f"{path}: no 'data' group (expected the robomimic layout data/demo_<i>/...)")
        data = f["data"]
        names = _demo_order(data.keys())
        if not names:
            raise PlayDataError(f"{path}: 'data' holds no demo_<i> groups")
        attrs = _attrs(data)
        why = world_cls.dataset_mismatch(attrs)
        if why:
            raise PlayDataError(f"{path}: {why}")
        episodes, size = [], None
        for name in names:
            g = data[name]
            if "states" not in g:
                raise PlayDataError(f"{path}: {name} has no 'states' dataset: the import replays simulator "
                                    "states (robomimic's and LIBERO's datasets store them); a file of images "
                                    "only cannot be imported")
            if "actions" not in g:
                raise PlayDataError(f"{path}: {name} has no 'actions' dataset")
            s, a = g["states"], g["actions"]
            if s.ndim != 2 or s.dtype.kind != "f" or s.shape[0] == 0:
                raise PlayDataError(f"{path}: {name}/states is {s.dtype} {s.shape}; expected (T, S) floats, T >= 1")
            if a.ndim != 2 or a.shape[0] != s.shape[0] or a.dtype.kind not in "fi":
                raise PlayDataError(f"{path}: {name}/actions is {a.dtype} {a.shape}; expected ({s.shape[0]}, N) "
                                    "numbers, one per state")
            key = _first(g, SOURCE_IMAGE)
            if key is not None and size is None and g[key].ndim == 4:
                size = int(g[key].shape[1])
            episodes.append(SourceEpisode(name, int(s.shape[0])))
        widths = {data[e.name]["states"].shape[1] for e in episodes}
        if len(widths) > 1:
            raise PlayDataError(f"{path}: its episodes' states have different widths {sorted(widths)}: "
                                "not one scene")
    return attrs, episodes, size


# ------------------------------------------------------------------------------------- replay
_world = None  # this process's world


def _init(world: str, image_size: int) -> None:
    global _world
    from sim.world import make_world

    _world = make_world(world, image_size=image_size)


def _replay(job: tuple[str, str]) -> tuple[str, dict[str, np.ndarray]]:
    """One episode's arrays in the ``play.h5`` layout, rendered from its stored states."""
    path, name = job
    world = _world
    with h5py.File(path, "r") as f:
        g = f["data"][name]
        states = np.asarray(g["states"][:], np.float64)
        actions = np.asarray(g["actions"][:], np.float32)
        eef_key = _first(g, SOURCE_EEF_POS)
        recorded = np.asarray(g[eef_key][:], np.float64) if eef_key else None
    if states.shape[1] != world.state_size:
        raise PlayDataError(f"{path}: {name}'s states are {states.shape[1]} wide, {world.env_name}'s "
                            f"{world.state_size}: the file is of another scene or model")
    objects = list(world.task_objects)
    names = {o: list(world.object_state_names[o]) for o in objects}
    cols: dict[str, list] = {}
    last = [0] * len(objects)
    for state in states:
        world.set_state(state)
        obs = world.observe().as_dict()
        last = state_codes(world.object_states(), last, objects, names)
        obs["object_states"] = np.asarray(last, np.int16)
        for k, v in obs.items():
            cols.setdefault(k, []).append(v)
    arrays = {k: np.asarray(v) for k, v in cols.items()}
    if recorded is not None and recorded.shape == (len(states), 3):
        off = float(np.median(np.linalg.norm(arrays["robot0_eef_pos"] - recorded, axis=1)))
        if off > EEF_TOLERANCE:
            raise PlayDataError(f"{path}: {name}: replayed in {world.env_name}, the gripper is {100 * off:.1f} cm "
                                f"from where the file recorded it ({eef_key}): its states are of another "
                                "scene or model")
    core = ("agentview_image", "agentview_segmentation", "robot0_eef_pos", "robot0_eef_quat",
            "robot0_gripper_qpos", "object_states")
    out = {k: arrays[k] for k in core}
    out.update({f"obs/{k}": v for k, v in arrays.items() if k not in core})
    out.update(actions=actions, states=states, skill=np.full(len(states), -1, np.int16))
    return name, pack_episode(out)  # the image streams deflated here, in the worker


def _replayed(path: Path, names: list[str], world: str, image_size: int, executor) -> Iterator:
    jobs = [(str(path), n) for n in names]
    if executor.runs_here(len(jobs)):
        global _world
        _init(world, image_size)
        try:
            yield from map(_replay, jobs)
        finally:  # its GL context freed now, not by the interpreter's teardown
            _world.close()
            _world = None
        return
    # an episode is a unit: workers read the source file by its path
    yield from executor.map(_replay, jobs, _init, (world, image_size))


@dataclass
class ImportPlan:
    """What an import will do, every input checked (see :func:`plan_import`)."""

    src: Path
    out: Path
    world: str
    episodes: list[SourceEpisode]
    image_size: int
    attrs: dict


def plan_import(src: str | os.PathLike, out: str | os.PathLike, world: str = "libero",
                image_size: int | None = None, episodes: int | None = None) -> ImportPlan:
    """Check everything an import needs before any simulator starts (the file, its scene, the
    output, the world's simulator); one-line errors."""
    from sim.world import check_available, world_class

    src, out = Path(src), check_writable(out)
    if src.exists() and out.exists() and src.resolve() == out.resolve():
        raise PlayDataError(f"--out {out} is the file being imported: write the import elsewhere")
    cls = world_class(world)
    if not hasattr(cls, "dataset_mismatch"):
        raise PlayDataError(f"the {world} world has no dataset import")
    attrs, eps, size = inspect_source(src, cls)
    if episodes is not None:
        if episodes < 1:
            raise PlayDataError(f"--episodes must be at least 1, got {episodes}")
        eps = eps[:episodes]
    n = int(image_size or size or getattr(cls, "image_size_default", 128))
    if not 16 <= n <= 1024:
        raise PlayDataError(f"--image-size must be in 16..1024, got {n}" if image_size else
                            f"{src}'s images are {n} pixels high: choose the rendered size with --image-size N (16..1024)")
    check_available(world)
    return ImportPlan(src, out, world, eps, n, attrs)


def run_import(plan: ImportPlan, workers: int = 1, progress: Callable[[int, int], None] | None = None,
               executor=None) -> dict:
    """Replay and write ``plan`` (atomically) with ``executor`` (None: ``workers`` local processes;
    the file does not depend on it); returns a summary (episodes, frames, image size)."""
    from executor import LocalExecutor
    from sim.world import world_class

    executor = executor or LocalExecutor(workers)
    cls, attrs, n = world_class(plan.world), plan.attrs, plan.image_size
    source = {"file": plan.src.name, "episodes": [e.name for e in plan.episodes],
              **{k: attrs[k] for k in ("env_name", "bddl_file_name", "problem_info", "env_args") if k in attrs}}
    env_args = {"image_size": n, "control_hz": getattr(cls, "control_hz", 10), "world": plan.world,
                "objects": list(cls.task_objects), "imported_from": source}
    frames = 0
    with PlayWriter(plan.out, cls.env_name, env_args, dict(cls.segmentation_ids),
                    {o: list(cls.object_state_names[o]) for o in cls.task_objects}, list(cls.skills)) as w:
        for name, arrays in _replayed(plan.src, [e.name for e in plan.episodes], plan.world, n, executor):
            w.add_episode(arrays, seed=int(name[5:]))
            frames += len(arrays["actions"])
            if progress:
                progress(1, len(arrays["actions"]))
    return {"path": str(plan.out), "episodes": len(plan.episodes), "frames": frames, "image_size": n}


def import_dataset(src: str | os.PathLike, out: str | os.PathLike, world: str = "libero",
                   image_size: int | None = None, episodes: int | None = None, workers: int = 1,
                   progress: Callable[[int, int], None] | None = None, executor=None) -> dict:
    """Write ``src`` (robomimic layout with ``states``) as a ``play.h5`` of ``world`` at ``out``,
    atomically; ``image_size`` defaults to the file's own, ``episodes`` to all of them.  Returns a
    summary (episodes, frames, image size)."""
    return run_import(plan_import(src, out, world, image_size, episodes), workers, progress, executor)
