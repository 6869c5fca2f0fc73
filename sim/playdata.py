"""The ``play.h5`` layout (robomimic / LIBERO style): the one module that spells its keys.

::

    data/                       attrs: env_name, env_args (JSON), total, segmentation_ids (JSON),
                                       gt_object_states (JSON), gt_skills (JSON)
      demo_<i>/                 attrs: num_samples, seed
        actions      (T, 7) float32
        obs/agentview_image         (T, H, W, 3) uint8
        obs/agentview_segmentation  (T, H, W) int16
        obs/robot0_eef_pos          (T, 3) float32
        obs/robot0_eef_quat         (T, 4) float32   (an addition to the DESIGN layout)
        obs/robot0_gripper_qpos     (T, 2) float32
        states       (T, S) float64
        gt/object_states  (T, K) int16    evaluation only
        gt/skill          (T,) int16      evaluation only

Writing goes to a temporary file that is renamed into place when complete, so an interrupted run
never leaves a half-written dataset.  Reading validates the layout and reports what is missing in
one line.  Ground truth is reachable only through :meth:`PlayData.ground_truth`, so code that must
not see it (the symbolizer) simply never calls it.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from sim.files import clean_stale_temps, replacing, temp_beside, umask_mode
from sim.layout import (  # noqa: F401
    ACTIONS,
    EEF_POS,
    EEF_QUAT,
    GRIPPER,
    GT_GROUP,
    GT_OBJECT_STATES,
    GT_SKILL,
    IMAGE,
    REQUIRED,
    SEGMENTATION,
    STATES,
)
from sim.names import BadNameError, check_name, short

_DEMO = re.compile(r"^demo_(\d+)$")


class PlayDataError(ValueError):
    """A dataset that cannot be read as ``play.h5``; the message names the file and what is wrong."""


def open_hdf5(path: Path) -> "h5py.File":
    """``path`` opened read-only as HDF5, or a one-line :class:`PlayDataError` saying what it is
    instead (missing, a directory, not HDF5), without h5py's low-level wording and timestamps."""
    if not path.exists():
        raise PlayDataError(f"{path}: no such file")
    if path.is_dir():
        raise PlayDataError(f"{path}: a directory, not an HDF5 file")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        # h5py says "Unable to synchronously open file (file signature not found)": keep the reason
        why = re.search(r"\(([^();]*)", str(e))
        raise PlayDataError(f"{path}: not a readable HDF5 file ({why[1].strip() if why else e})") from None


def check_writable(path: str | os.PathLike) -> Path:
    """Fail early, in one line, when ``path`` cannot be created."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise PlayDataError(f"cannot write {path}: it is a directory")
    if parent.exists() and not parent.is_dir():
        raise PlayDataError(f"cannot write {path}: {parent} is not a directory")
    if not parent.is_dir():
        raise PlayDataError(f"cannot write {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise PlayDataError(f"cannot write {path}: directory {parent} is not writable")
    return path


@dataclass
class GroundTruth:
    """Evaluation-only labels of one episode."""

    object_states: np.ndarray  # (T, K) int16
    skill: np.ndarray  # (T,) int16
    objects: dict[str, list[str]]  # object -> state names, in the column order of object_states
    skills: list[str]

    def state_names(self, t: int) -> dict[str, str]:
        return {obj: names[self.object_states[t, k]] for k, (obj, names) in enumerate(self.objects.items())}


# ------------------------------------------------------------------------------------- writing
CHUNK_FRAMES = 32  # frames per stored chunk of an image stream


@dataclass
class Packed:
    """An image stream already cut into HDF5 chunks and deflated (``zlib`` level 1, HDF5's gzip
    filter's format), as a worker sends it: the command that writes the file only copies the
    chunks in, and 20 times fewer bytes travel to it."""

    shape: tuple
    dtype: str
    chunks: list  # bytes per chunk of CHUNK_FRAMES frames, the last one padded with zeros

    def __len__(self) -> int:
        return self.shape[0]


def pack(a: np.ndarray) -> Packed:
    """``a`` (T, ...) as :class:`Packed` chunks."""
    import zlib

    a = np.ascontiguousarray(a)
    n = min(len(a), CHUNK_FRAMES)
    chunks = []
    for s in range(0, len(a), n):
        part = a[s:s + n]
        if len(part) < n:  # HDF5 stores an edge chunk whole
            part = np.concatenate([part, np.zeros((n - len(part),) + a.shape[1:], a.dtype)])
        chunks.append(zlib.compress(part.tobytes(), 1))
    return Packed(a.shape, a.dtype.str, chunks)


def pack_episode(arrays: dict) -> dict:
    """An episode's arrays (:meth:`PlayWriter.add_episode`'s) with its image streams packed."""
    out = dict(arrays)
    out["agentview_image"] = pack(np.asarray(arrays["agentview_image"], np.uint8))
    out["agentview_segmentation"] = pack(np.asarray(arrays["agentview_segmentation"], np.int16))
    for key, value in arrays.items():
        if key.startswith("obs/") and value.ndim == 4 and value.dtype == np.uint8:
            out[key] = pack(value)
    return out


class PlayWriter:
    """Stream episodes into a new ``play.h5``; the file appears only when :meth:`close` succeeds.

    Use as a context manager; an exception inside the block removes the temporary file.
    """

    def __init__(self, path: str | os.PathLike, env_name: str, env_args: dict,
                 segmentation_ids: dict[str, int], gt_object_states: dict[str, list[str]],
                 gt_skills: list[str], compression: str | None = "gzip"):
        self.path = check_writable(path)
        clean_stale_temps(self.path)
        self._tmp = temp_beside(self.path)
        self._f = h5py.File(self._tmp, "w")
        self._data = self._f.create_group("data")
        self._data.attrs["env_name"] = env_name
        self._data.attrs["env_args"] = json.dumps(env_args, sort_keys=True)
        self._data.attrs["segmentation_ids"] = json.dumps(segmentation_ids)
        self._data.attrs["gt_object_states"] = json.dumps(gt_object_states)
        self._data.attrs["gt_skills"] = json.dumps(list(gt_skills))
        self._compression = compression
        self._total = 0
        self._count = 0

    def add_episode(self, arrays: dict[str, np.ndarray], seed: int) -> str:
        """Write one episode (the keys of :meth:`sim.operator.Episode.arrays`); returns its name."""
        name = f"demo_{self._count}"
        g = self._data.create_group(name)
        T = len(arrays["actions"])
        g.attrs["num_samples"] = T
        g.attrs["seed"] = int(seed)
        comp = dict(compression=self._compression, compression_opts=1) if self._compression == "gzip" else (
            dict(compression=self._compression) if self._compression else {})

        def stream(key: str, value, dtype=None) -> None:
            if isinstance(value, Packed):
                if self._compression != "gzip":
                    raise ValueError("packed streams are deflated: the writer's compression must be gzip")
                n = min(value.shape[0], CHUNK_FRAMES)
                ds = g.create_dataset(key, shape=value.shape, dtype=np.dtype(value.dtype),
                                      chunks=(n,) + tuple(value.shape[1:]), **comp)
                for k, c in enumerate(value.chunks):
                    ds.id.write_direct_chunk((k * n,) + (0,) * (len(value.shape) - 1), c)
            else:
                value = value if dtype is None else value.astype(dtype)
                g.create_dataset(key, data=value, chunks=(min(T, CHUNK_FRAMES),) + value.shape[1:], **comp)

        g.create_dataset(ACTIONS, data=arrays["actions"].astype(np.float32))
        stream(IMAGE, arrays["agentview_image"])
        stream(SEGMENTATION, arrays["agentview_segmentation"], np.int16)
        g.create_dataset(EEF_POS, data=arrays["robot0_eef_pos"].astype(np.float32))
        g.create_dataset(EEF_QUAT, data=arrays["robot0_eef_quat"].astype(np.float32))
        g.create_dataset(GRIPPER, data=arrays["robot0_gripper_qpos"].astype(np.float32))
        g.create_dataset(STATES, data=arrays["states"].astype(np.float64))
        g.create_dataset(GT_OBJECT_STATES, data=arrays["object_states"].astype(np.int16))
        g.create_dataset(GT_SKILL, data=arrays["skill"].astype(np.int16))
        for key, value in arrays.items():  # a world's further streams (an eye-in-hand camera)
            if not key.startswith("obs/"):
                continue
            if isinstance(value, Packed) or (value.ndim == 4 and value.dtype == np.uint8):
                stream(key, value)
            else:
                g.create_dataset(key, data=value)
        self._count += 1
        self._total += T
        return name

    def set_attr(self, key: str, value) -> None:
        """Set a further attribute of ``data``."""
        self._data.attrs[key] = value

    def close(self) -> Path:
        """Finish the file and move it into place."""
        self._data.attrs["total"] = self._total
        self._f.close()
        os.chmod(self._tmp, umask_mode())  # mkstemp makes 0600; a dataset is meant to be shared
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._f.close()
        finally:
            self._tmp.unlink(missing_ok=True)

    def __enter__(self) -> "PlayWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# ------------------------------------------------------------------------------------- reading
class PlayData:
    """Read-only access to a ``play.h5`` (or any robomimic/LIBERO file with the same keys).

    ``image_key`` and ``segmentation_key`` name other camera streams of a foreign dataset.
    """

    def __init__(self, path: str | os.PathLike, image_key: str = IMAGE, segmentation_key: str = SEGMENTATION):
        self.path = Path(path)
        self._f = open_hdf5(self.path)
        if "data" not in self._f:
            self._f.close()
            raise PlayDataError(f"{self.path}: no 'data' group (expected the robomimic layout data/demo_<i>/...)")
        self._data = self._f["data"]
        self.image_key = image_key
        self.segmentation_key = segmentation_key
        names = [k for k in self._data.keys() if _DEMO.match(k)]
        if not names:
            self._f.close()
            raise PlayDataError(f"{self.path}: 'data' holds no demo_<i> groups")
        self.episodes: list[str] = sorted(names, key=lambda k: int(_DEMO.match(k).group(1)))
        for ep in self.episodes:
            for key in (image_key, ACTIONS):
                if key not in self._data[ep]:
                    self._f.close()
                    raise PlayDataError(f"{self.path}: {ep} has no '{key}' dataset")

    # -- attributes
    @property
    def attrs(self) -> dict:
        return dict(self._data.attrs)

    @property
    def env_name(self) -> str:
        return str(self._data.attrs.get("env_name", ""))

    @property
    def env_args(self) -> dict:
        raw = self._data.attrs.get("env_args")
        return json.loads(raw) if raw is not None else {}

    @property
    def segmentation_ids(self) -> dict[str, int]:
        raw = self._data.attrs.get("segmentation_ids")
        if raw is None:
            raise PlayDataError(f"{self.path}: data.attrs has no 'segmentation_ids' (JSON {{object: id}})")
        try:
            ids = json.loads(raw)
        except (TypeError, ValueError):
            raise PlayDataError(f"{self.path}: data.attrs['segmentation_ids'] is not JSON "
                                "(expected {\"object\": instance id, ...})") from None
        if not isinstance(ids, dict) or not ids:
            raise PlayDataError(f"{self.path}: data.attrs['segmentation_ids'] must be a JSON object "
                                f"{{\"object\": instance id}}, not {type(ids).__name__}")
        out: dict[str, int] = {}
        for k, v in ids.items():
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < 2 ** 15:
                raise PlayDataError(f"{self.path}: segmentation id of {short(k)} is {short(str(v))}, "
                                    "not a whole number in 0..32767")
            try:
                out[check_name(k)] = v
            except BadNameError as e:
                raise PlayDataError(f"{self.path}: segmentation_ids: {e}") from None
        return out

    def __len__(self) -> int:
        return len(self.episodes)

    def num_samples(self, ep: str) -> int:
        return int(self._group(ep)[ACTIONS].shape[0])

    @property
    def total(self) -> int:
        return sum(self.num_samples(ep) for ep in self.episodes)

    def seed(self, ep: str) -> int | None:
        s = self._group(ep).attrs.get("seed")
        return None if s is None else int(s)

    # -- per-episode arrays (numpy, loaded whole)
    def _group(self, ep: str):
        if ep not in self._data or not _DEMO.match(ep):
            raise PlayDataError(f"{self.path}: no episode {ep!r}; episodes are demo_0 .. demo_{len(self) - 1}")
        return self._data[ep]

    def _read(self, ep: str, key: str, sl=slice(None)) -> np.ndarray:
        g = self._group(ep)
        if key not in g:
            raise PlayDataError(f"{self.path}: {ep} has no '{key}' dataset")
        return g[key][sl]

    def images(self, ep: str, sl=slice(None)) -> np.ndarray:
        return self._read(ep, self.image_key, sl)

    def image(self, ep: str, t: int) -> np.ndarray:
        T = self.num_samples(ep)
        if not 0 <= t < T:
            raise PlayDataError(f"{self.path}: {ep} has frames 0..{T - 1}, not {t}")
        return self._read(ep, self.image_key, t)

    def stream(self, ep: str, key: str, sl=slice(None)) -> np.ndarray:
        """Frames ``sl`` of any dataset of episode ``ep`` (e.g. ``obs/robot0_eye_in_hand_image``)."""
        return self._read(ep, key, sl)

    def segmentation(self, ep: str, sl=slice(None)) -> np.ndarray:
        return self._read(ep, self.segmentation_key, sl)

    def actions(self, ep: str) -> np.ndarray:
        return self._read(ep, ACTIONS)

    def states(self, ep: str, sl=slice(None)) -> np.ndarray:
        return self._read(ep, STATES, sl)

    def eef_pos(self, ep: str) -> np.ndarray:
        return self._read(ep, EEF_POS)

    def eef_quat(self, ep: str) -> np.ndarray:
        return self._read(ep, EEF_QUAT)

    def gripper_qpos(self, ep: str) -> np.ndarray:
        return self._read(ep, GRIPPER)

    def proprio(self, ep: str, only: tuple[str, ...] | None = None) -> dict[str, np.ndarray]:
        """Whichever of eef position, eef orientation and gripper opening the episode has (``only``:
        of those names, just these, e.g. ``("eef_pos",)``: the rest is not read)."""
        g = self._group(ep)
        keys = {"eef_pos": EEF_POS, "eef_quat": EEF_QUAT, "gripper_qpos": GRIPPER}
        if only is not None:
            unknown = set(only) - set(keys)
            if unknown:
                raise ValueError(f"no proprioception named {sorted(unknown)}; there are {sorted(keys)}")
            keys = {name: keys[name] for name in only}
        return {name: g[key][:] for name, key in keys.items() if key in g}

    def has(self, ep: str, key: str) -> bool:
        return key in self._group(ep)

    def check(self, segmentation: bool = True) -> None:
        """Raise :class:`PlayDataError` (one line) unless every episode's streams have the shapes
        and types of the layout and the same length: RGB uint8 images, a segmentation of the
        images' size, actions, and any proprioception present.  Reads shapes only, no pixels."""
        shape0 = None
        for ep in self.episodes:
            g = self._group(ep)
            img = g[self.image_key]
            T = img.shape[0] if img.ndim else 0
            if img.ndim != 4 or img.shape[3] != 3 or img.dtype != np.uint8:
                raise PlayDataError(f"{self.path}: {ep}/{self.image_key} is {img.dtype} {img.shape}; "
                                    "expected RGB uint8 frames (T, H, W, 3)")
            if shape0 is None:
                shape0 = img.shape[1:]
            elif img.shape[1:] != shape0:
                raise PlayDataError(f"{self.path}: {ep}'s frames are {img.shape[2]}x{img.shape[1]}, "
                                    f"the first episode's {shape0[1]}x{shape0[0]}")
            if T == 0:
                raise PlayDataError(f"{self.path}: {ep} has no frames")
            expect = {ACTIONS: (T, None)}
            if segmentation:
                expect[self.segmentation_key] = (T,) + img.shape[1:3]
            expect.update({EEF_POS: (T, 3), EEF_QUAT: (T, 4), GRIPPER: (T, None)})
            for key, shape in expect.items():
                if key not in g:
                    if key in (ACTIONS, self.segmentation_key):
                        raise PlayDataError(f"{self.path}: {ep} has no '{key}' dataset")
                    continue
                d = g[key]
                ok = (isinstance(d, h5py.Dataset) and d.ndim == len(shape)
                      and all(want is None or have == want for have, want in zip(d.shape, shape))
                      and (d.dtype.kind in "iu" if key == self.segmentation_key else d.dtype.kind in "fiu"))
                if not ok:
                    want = "x".join("N" if w is None else str(w) for w in shape)
                    got = f"{d.dtype} {d.shape}" if isinstance(d, h5py.Dataset) else "a group"
                    raise PlayDataError(f"{self.path}: {ep}/{key} is {got}; expected ({want})"
                                        + (" integer instance ids" if key == self.segmentation_key else "")
                                        + f", as many as the {T} frames")

    # -- ground truth: evaluation only
    def ground_truth(self, ep: str) -> GroundTruth:
        """The simulator's labels for ``ep``.  For evaluation; the symbolizer never calls this."""
        g = self._group(ep)
        if GT_GROUP not in g:
            raise PlayDataError(f"{self.path}: {ep} has no '{GT_GROUP}/' group (ground truth is only in generated data)")
        objects = json.loads(self._data.attrs.get("gt_object_states", "{}"))
        skills = json.loads(self._data.attrs.get("gt_skills", "[]"))
        return GroundTruth(np.asarray(g[GT_OBJECT_STATES][:]), np.asarray(g[GT_SKILL][:]), objects, skills)

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "PlayData":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------------------------------------- merging
#: ``data`` attributes that must agree for play files to be merged (one world, one labelling)
_MERGE_KEYS = ("env_name", "segmentation_ids", "gt_object_states", "gt_skills")


def merge_play(sources: list[str | os.PathLike], out: str | os.PathLike, progress=None) -> Path:
    """One ``play.h5`` with every episode of ``sources`` in order (renumbered ``demo_0``...), as
    several recording sessions of one scene; the episodes' compressed chunks are copied as they are.
    The files must share their world and labels; ``env_args`` are the first's, with
    ``merged_from`` (the sources' names and their own ``env_args``) added.  Written atomically."""
    if not sources:
        raise PlayDataError("no play files to merge")
    return join_play(sources, out, progress, merged=True)


def join_play(sources: list[str | os.PathLike], out: str | os.PathLike, progress=None,
              merged: bool = False, drop_attrs: tuple[str, ...] = ()) -> Path:
    """:func:`merge_play`'s work: with ``merged`` False the first file's ``env_args`` are kept as
    they are (the parts of one recording, :func:`sim.generate.generate_play`'s); ``drop_attrs``:
    the first file's ``data`` attributes left out."""
    path = check_writable(out)
    files = [PlayData(s) for s in sources]
    try:
        first = files[0].attrs
        for p in files[1:]:
            for key in _MERGE_KEYS:
                if p.attrs.get(key) != first.get(key):
                    raise PlayDataError(f"{p.path}: its {key} differ from {files[0].path}'s: not the same world")
        clean_stale_temps(path)
        with replacing(path, suffix="") as tmp:
            with h5py.File(tmp, "w") as f:
                data = f.create_group("data")
                for key, value in first.items():
                    if key not in drop_attrs:
                        data.attrs[key] = value
                if merged:
                    env_args = files[0].env_args
                    env_args["merged_from"] = [{"file": p.path.name, "env_args": p.env_args} for p in files]
                    data.attrs["env_args"] = json.dumps(env_args, sort_keys=True)
                n, total = 0, 0
                for p in files:
                    for ep in p.episodes:
                        p._f.copy(p._data[ep], data, name=f"demo_{n}")
                        n += 1
                        total += p.num_samples(ep)
                        if progress:
                            progress(n, sum(len(q) for q in files))
                data.attrs["total"] = total
    finally:
        for p in files:
            p.close()
    return path


def _copy_except(src: h5py.Group, dst: h5py.Group, skip: set[str]) -> None:
    """Everything in ``src`` into ``dst`` but the members at the relative paths ``skip``."""
    dst.attrs.update(src.attrs)
    for name, item in src.items():
        if name in skip:
            continue
        inner = {s.partition("/")[2] for s in skip if s.partition("/")[0] == name and s.partition("/")[2]}
        if inner and isinstance(item, h5py.Group):
            _copy_except(item, dst.create_group(name), inner)
        else:
            src.copy(item, dst, name=name)


def copy_play(source: str | os.PathLike, out: str | os.PathLike, leave_out=(), drop_attrs=(), attrs=None,
              add=None, episodes: int | None = None) -> Path:
    """A copy of the play file ``source`` without the episodes' members ``leave_out`` (paths inside
    an episode: ``gt``, ``obs/agentview_segmentation``) and the data attributes ``drop_attrs``,
    with ``attrs`` set on ``data`` and ``add(episode, group)`` called on each episode's copy;
    ``episodes``: only ``demo_0`` ... ``demo_{episodes-1}`` (a recording's episode is a pure
    function of its seed and index, so these are what a recording of that many would hold).
    Written to a temporary file renamed into place when complete."""
    if episodes is not None:
        with PlayData(source) as p:
            if not 1 <= episodes <= len(p):
                raise PlayDataError(f"{source}: holds {len(p)} episodes, cannot keep the first {episodes}")
    path = check_writable(out)
    clean_stale_temps(path)
    with replacing(path, suffix="") as tmp:
        with h5py.File(source, "r") as src, h5py.File(tmp, "w") as f:
            f.attrs.update(src.attrs)
            for name, item in src.items():
                if name != "data":
                    src.copy(item, f, name=name)
            data = f.create_group("data")
            data.attrs.update({k: v for k, v in src["data"].attrs.items() if k not in drop_attrs})
            data.attrs.update(attrs or {})
            total = 0
            for ep, g in src["data"].items():
                if not isinstance(g, h5py.Group) or not _DEMO.match(ep):
                    src["data"].copy(g, data, name=ep)
                    continue
                if episodes is not None and int(_DEMO.match(ep).group(1)) >= episodes:
                    continue
                _copy_except(g, data.create_group(ep), set(leave_out))
                total += int(g.attrs.get("num_samples", 0))
                if add is not None:
                    add(ep, data[ep])
            if episodes is not None:
                data.attrs["total"] = total
    return path


def rgb_only_copy(source: str | os.PathLike, out: str | os.PathLike) -> Path:
    """A copy of ``source`` as a camera gives it: no segmentation and no ground truth (``gt/``,
    the ids and the state and skill names)."""
    return copy_play(source, out, leave_out=(SEGMENTATION, GT_GROUP),
                     drop_attrs=("segmentation_ids", "gt_object_states", "gt_skills"))
