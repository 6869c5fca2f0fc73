"""``vis2plan track``: object masks for a dataset that has RGB images only, written into a copy of
it as its segmentation, so that ``symbolize`` and every later command work unchanged.

Episodes are tracked independently (in worker processes) and each is kept, as it is finished, in
``OUT.parts/`` under a digest of everything that decides it, so an interrupted run resumes where
it stopped. The copy is assembled in a temporary file renamed into place when complete; the input
is never written to. Tracking reads the images only: never a segmentation, never ``gt/``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import h5py
import numpy as np

from sim.files import replacing
from sim.layout import IMAGE, SEGMENTATION
from sim.playdata import PlayData, PlayDataError, check_writable, copy_play
from track.marks import ROBOT, MarkedFrame, MarksError, load_marks

#: method name -> "module:class"; ``--method NAME[:PATH]``
METHODS = {"propagate": "track.propagate:PropagateMethod", "owlv2": "track.detect:Owlv2Method",
           "sam2": "track.sam2video:Sam2Method"}


#: the tracker's own code: parts kept by another version are not reused
CODE_HASH = hashlib.sha1(b"".join(f.read_bytes() for f in sorted(Path(__file__).parent.glob("*.py")))).hexdigest()[:10]


class TrackError(ValueError):
    """Bad input to the tracker; the message names the problem in one line."""


@dataclass
class TrackConfig:
    """Everything that decides a tracking run (recorded in the output's ``data.attrs['tracks']``)."""

    objects: list[str]
    marks: str = ""  # the marks JSON file ("" for a method that finds the objects by name)
    method: str = "propagate"
    image_key: str = IMAGE
    segmentation_key: str = SEGMENTATION
    workers: int = 2
    seed: int = 0
    settings: dict = field(default_factory=dict)  # the method's own settings, by name
    #: the robot's model (MJCF or URDF) and the camera's calibration file (:mod:`track.robot`):
    #: the robot's mask is then rendered from the proprioception, not estimated ("": marks only)
    robot_model: str = ""
    camera: str = ""
    proprio: list[str] = field(default_factory=list)  # the proprioception keys ([]: the model's default)

    def to_dict(self) -> dict:
        out = {"objects": list(self.objects), "marks": str(self.marks), "method": self.method,
               "image_key": self.image_key, "segmentation_key": self.segmentation_key, "seed": self.seed,
               "settings": dict(self.settings)}
        if self.robot_model or self.camera:
            out.update(robot_model=str(self.robot_model), camera=str(self.camera), proprio=list(self.proprio))
        return out


def split_method(spec: str) -> tuple[str, str | None]:
    """``"owlv2:/ckpt"`` -> ("owlv2", "/ckpt"); ``"propagate"`` -> ("propagate", None)."""
    name, _, arg = spec.partition(":")
    if name not in METHODS:
        raise TrackError(f"unknown tracking method {name!r}; methods are {', '.join(sorted(METHODS))}")
    return name, (arg or None)


def method_class(spec: str) -> type:
    from sim.lazy import resolve

    return resolve(METHODS[split_method(spec)[0]])


def make_method(spec: str, marks: list[MarkedFrame], marked_images: list[np.ndarray], settings: dict, seed: int,
                objects: list[str] | None = None):
    """The method ``spec`` names, set up with the marked frames (and the objects' names)."""
    cls, arg = method_class(spec), split_method(spec)[1]
    if getattr(cls, "needs_marks", True):
        return cls(arg, marks, marked_images, settings=settings, seed=seed)
    return cls(arg, marks, marked_images, settings=settings, seed=seed, objects=objects)


def _digest(play: PlayData, cfg: TrackConfig, marks_path: Path | None, marks: list[MarkedFrame], robot=None) -> str:
    st = os.stat(play.path)
    blob = {"data": [str(Path(play.path).resolve()), st.st_size, st.st_mtime_ns], **cfg.to_dict()}
    if robot is not None:  # the files' contents decide the masks, not their names
        blob["robot"] = [hashlib.sha1(Path(f).read_bytes()).hexdigest() for f in (robot.model, robot.camera)]
        blob["proprio"] = list(robot.proprio)
    if marks_path is not None:
        blob["marks_sha"] = hashlib.sha1(marks_path.read_bytes()).hexdigest()
        # the masks the marks made (from their label images too): only files the marks name count,
        # not whatever else lies beside them (a FIFO there would hang a read)
        blob["labels"] = [hashlib.sha1(m.labels.tobytes()).hexdigest() for m in marks]
    blob["code"] = CODE_HASH
    return hashlib.sha1(json.dumps(blob, sort_keys=True).encode()).hexdigest()[:16]


# ------------------------------------------------------------------------- worker processes
_W: dict = {}


def _init(path: str, image_key: str, spec: str, marks: list[MarkedFrame], images: list[np.ndarray],
          settings: dict, seed: int, objects: list[str], robot=None) -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import cv2

    cv2.setNumThreads(1)
    _W.update(play=PlayData(path, image_key=image_key),
              method=make_method(spec, marks, images, settings, seed, objects),
              marks={m.episode: m for m in marks}, robot=robot,
              renderer=robot.renderer() if robot is not None else None)
    if "torch" in sys.modules:  # a model's method: one thread per worker process
        sys.modules["torch"].set_num_threads(1)


def _episode(method, play: PlayData, ep: str, mark, robot, renderer) -> np.ndarray:
    """One episode's labels, with its robot rendered from its proprioception if the robot is known."""
    if renderer is None:
        return method.track_episode(play.images(ep), mark)
    return method.track_episode(play.images(ep), mark, robot=renderer.render(robot.proprioception(play, ep), behind=True))


def _work(ep: str) -> tuple[str, np.ndarray]:
    return ep, _episode(_W["method"], _W["play"], ep, _W["marks"].get(ep), _W["robot"], _W["renderer"])


class TrackJob:
    """A checked tracking run: ``TrackJob(play, out, cfg)`` validates everything (the marks, the
    method, the output path) before any work; :meth:`run` tracks and writes."""

    def __init__(self, play_path: str | os.PathLike, out: str | os.PathLike, cfg: TrackConfig):
        play_path, out = Path(play_path), Path(out)
        if out.exists() and play_path.exists() and out.resolve() == play_path.resolve():
            raise TrackError(f"--out {out} is the input dataset; tracking writes a copy, never over its input")
        if out.exists():
            raise TrackError(f"{out} exists; tracking never overwrites a file (remove it or choose another --out)")
        check_writable(out)
        if not cfg.objects:
            raise TrackError("no objects given; name the task objects, e.g. --objects bowl,pan,stove")
        if len(set(cfg.objects)) != len(cfg.objects) or ROBOT in cfg.objects:
            raise TrackError(f"objects {','.join(cfg.objects)}: each once, and not 'robot' (mark the robot as \"robot\")")
        if cfg.workers < 1:
            raise TrackError(f"workers must be at least 1, not {cfg.workers}")
        self.name, _ = split_method(cfg.method)
        self.play_path, self.out, self.cfg = play_path, out, cfg
        with PlayData(play_path, image_key=cfg.image_key) as play:
            first = play.image(play.episodes[0], 0)
            if first.ndim != 3 or first.shape[2] != 3 or first.dtype != np.uint8:
                raise TrackError(f"{play_path}: '{cfg.image_key}' must hold RGB uint8 images, not {first.dtype} {first.shape}")
            ep0 = play.episodes[0]
            if cfg.segmentation_key == cfg.image_key:
                raise TrackError(f"--segmentation-key {cfg.segmentation_key} is the images' key: the masks would "
                                 "replace the frames they are tracked on")
            if play.has(ep0, cfg.segmentation_key):  # an existing stream is replaced only if it is masks
                old = play.stream(ep0, cfg.segmentation_key, slice(0, 1))
                if old.ndim != 3 or old.shape[1:] != first.shape[:2] or not np.issubdtype(old.dtype, np.integer):
                    raise TrackError(f"--segmentation-key {cfg.segmentation_key} names the dataset's "
                                     f"{old.dtype} {tuple(old.shape[1:])} stream, not a segmentation; the copy "
                                     "replaces only masks (choose a new key, e.g. obs/tracked_segmentation)")

            def image_of(ep, t):
                if not 0 <= t < play.num_samples(ep):
                    raise IndexError(t)
                return play.image(ep, t)

            needs_marks = getattr(method_class(cfg.method), "needs_marks", True)
            if needs_marks and not cfg.marks:
                raise TrackError(f"--method {self.name} needs --marks (each object marked once on one frame)")
            self.robot, self._renderer, robot_mask_of = None, None, None
            if bool(cfg.robot_model) != bool(cfg.camera):
                raise TrackError("--robot-model and --camera go together: the robot is rendered from its model "
                                 "through the calibrated camera")
            if cfg.robot_model:
                from track.robot import robot_source

                if not getattr(method_class(cfg.method), "takes_robot", False):
                    raise TrackError(f"--method {self.name} does not take a rendered robot (--robot-model); "
                                     "use propagate")
                self.robot = robot_source(play, cfg.robot_model, cfg.camera, cfg.proprio)
                self._renderer = self.robot.renderer()

                def robot_mask_of(ep, t):
                    return self._renderer.render(self.robot.proprioception(play, ep)[t:t + 1])[0][0]
            marks_path = Path(cfg.marks) if cfg.marks else None
            try:
                self.marks = (load_marks(marks_path, cfg.objects, image_of, first.shape[:2], play.episodes, cfg.seed,
                                         robot_mask_of)
                              if marks_path is not None else [])
            finally:  # worker processes open their own (a GL context is not shared)
                if self._renderer is not None:
                    self._renderer.close()
                    self._renderer = None
            self.images = [play.image(m.episode, m.frame) for m in self.marks]
            self.episodes = list(play.episodes)
            self.frames = {ep: play.num_samples(ep) for ep in play.episodes}
            self.parts = out.parent / f".{out.name}.parts" / _digest(play, cfg, marks_path, self.marks, self.robot)
        # bad settings or a bad checkpoint fail here, before any work
        self.method = make_method(cfg.method, self.marks, self.images, cfg.settings, cfg.seed, cfg.objects)

    @property
    def total(self) -> int:
        return sum(self.frames.values())

    def run(self, progress: Callable[[str, int, bool], None] | None = None, executor=None) -> Path:
        """Track every episode not yet kept in the parts folder, then write the copy.
        ``progress(episode, frames, resumed)`` is called per episode. Episodes are units of
        ``executor`` (None: ``cfg.workers`` local processes), which read the play file by its path;
        a method that cannot be run in parallel (a model on a GPU) runs here."""
        from executor import LocalExecutor

        cfg, parts = self.cfg, self.parts
        executor = executor or LocalExecutor(cfg.workers)
        parts.mkdir(parents=True, exist_ok=True)
        todo = []
        for ep in self.episodes:
            if (parts / f"{ep}.npz").exists():
                if progress:
                    progress(ep, self.frames[ep], True)
            else:
                todo.append(ep)

        def keep(ep: str, labels: np.ndarray) -> None:
            with replacing(parts / f"{ep}.npz") as tmp:
                np.savez_compressed(tmp, labels=labels)
            if progress:
                progress(ep, len(labels), False)

        by_ep = {m.episode: m for m in self.marks}
        if executor.runs_here(len(todo)) or not getattr(self.method, "parallel", True):
            renderer = self.robot.renderer() if self.robot is not None and todo else None
            try:
                with PlayData(self.play_path, image_key=cfg.image_key) as play:
                    for ep in todo:
                        keep(ep, _episode(self.method, play, ep, by_ep.get(ep), self.robot, renderer))
            finally:
                if renderer is not None:
                    renderer.close()
        else:
            initargs = (str(self.play_path.resolve()), cfg.image_key, cfg.method, self.marks, self.images,
                        cfg.settings, cfg.seed, cfg.objects, self.robot)
            for ep, labels in executor.map(_work, todo, _init, initargs):
                keep(ep, labels)
        info = {"name": self.name, **getattr(self.method, "describe", lambda: {})()}
        if self.robot is not None:
            info["robot"] = self.robot.to_dict()
        robot = self.marks[0].robot if self.marks else bool(getattr(self.method, "robot_query", ""))
        _assemble(self.play_path, self.out, parts, cfg, self.marks, robot, info)
        shutil.rmtree(parts.parent, ignore_errors=True)
        return self.out


def track_play(play_path: str | os.PathLike, out: str | os.PathLike, cfg: TrackConfig,
               progress: Callable[[str, int, bool], None] | None = None) -> Path:
    """Track ``cfg.objects`` through every episode of ``play_path`` and write the copy ``out``
    with the masks as its segmentation (``segmentation_ids``: the objects 1..K, the robot K + 1
    as ``robot`` if marked). ``progress(episode, frames, resumed)`` is called per episode."""
    return TrackJob(play_path, out, cfg).run(progress)


def _assemble(play_path: Path, out: Path, parts: Path, cfg: TrackConfig, marks: list[MarkedFrame], robot: bool,
              method_info: dict) -> None:
    """A copy of the input (its own segmentation, if it had one, left out) with the tracked masks as
    its segmentation, renamed into place whole."""
    ids = {o: k + 1 for k, o in enumerate(cfg.objects)}
    if robot:
        ids[ROBOT] = len(cfg.objects) + 1
    tracks = {**cfg.to_dict(), "method_info": method_info, "marked": [[m.episode, m.frame] for m in marks],
              "input": str(play_path.resolve())}

    def add(ep: str, g: h5py.Group) -> None:
        with np.load(parts / f"{ep}.npz") as z:
            labels = z["labels"].astype(np.int16)
        g.create_dataset(cfg.segmentation_key, data=labels, compression="gzip", compression_opts=1,
                         chunks=(min(64, len(labels)),) + labels.shape[1:])

    copy_play(play_path, out, leave_out=(cfg.segmentation_key,),
              attrs={"segmentation_ids": json.dumps(ids), "tracks": json.dumps(tracks)}, add=add)


__all__ = ["METHODS", "TrackConfig", "TrackJob", "TrackError", "MarksError", "PlayDataError", "track_play", "split_method"]
