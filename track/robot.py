"""The robot's own mask, rendered from its model and its proprioception through the calibrated camera.

A robot knows where it is: a dataset records its joint positions (or, for a floating gripper, the
hand's pose and the fingers' opening), the robot's model is an MJCF or URDF file MuJoCo loads, and
a camera used for manipulation is calibrated. So the robot's pixels need no estimating: MuJoCo
renders the robot alone, offscreen, for every frame, and the tracker takes them as they are
(:mod:`track.propagate`). No learned weights, no simulator of the scene: the robot's model, the
camera file and the dataset's proprioception are all a real robot has.

The camera file (JSON, or YAML for a ``.yaml``/``.yml`` name) holds OpenCV's pinhole camera:
intrinsics in pixels (x right, y down, a pixel's centre at whole coordinates) and the camera's
pose in the robot model's world frame, its axes x right, y down, z forward (the direction it
looks)::

    {"width": 128, "height": 128,
     "fx": 137.25, "fy": 137.25, "cx": 63.5, "cy": 63.5,     # or "K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
     "position": [-0.02, -0.6, 0.8],                          # metres, the model's world frame
     "rotation": [[1, 0, 0], [0, -0.6, -0.8], [0, 0.8, -0.6]]}  # world from camera (columns: its axes)

(``"quaternion": [w, x, y, z]`` may stand for ``"rotation"``.) Distortion is not modelled: give
the intrinsics of the rectified images.

Proprioception is the concatenation of the dataset keys ``--proprio`` names, frame by frame, in
the order of the model's joint positions (``qpos``): for a model whose first joint is free (a
floating gripper) by default the hand's position, its orientation (w, x, y, z) and the fingers
(``obs/robot0_eef_pos, obs/robot0_eef_quat, obs/robot0_gripper_qpos``), else the arm's joints and
the fingers (``obs/robot0_joint_pos, obs/robot0_gripper_qpos``). The hand is the body the model's
last joint (a finger) hangs from; its projected motion is the hand's known motion in the image.
Geoms of the model in group 2 (:data:`OCCLUDER_GROUP`) are fixed scenery that hides part of the
robot in every pose, such as the table its mount stands in: drawn, never counted as the robot.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.layout import EEF_POS, EEF_QUAT, GRIPPER

#: proprioception keys by default: a floating gripper's (first joint free) and an arm's
FLOATING_PROPRIO = (EEF_POS, EEF_QUAT, GRIPPER)
ARM_PROPRIO = ("obs/robot0_joint_pos", GRIPPER)
#: a rendered robot whose box is further than this from the marked robot box (pixels, or 4 % of
#: the image's larger side if that is more) says the camera file or the model is wrong
BOX_TOLERANCE = 4
#: geoms of a robot model in this group are fixed scenery that hides part of the robot (the table
#: its mount stands in): drawn, so they hide what is behind them, but never the robot's pixels
OCCLUDER_GROUP = 2
_INTRINSICS = ("fx", "fy", "cx", "cy")
CAMERA_KEYS = {"width", "height", "K", "position", "rotation", "quaternion", *_INTRINSICS}


class RobotModelError(ValueError):
    """A robot model, camera file or proprioception that cannot be used; one line naming it."""


# ------------------------------------------------------------------------------------ camera
@dataclass(frozen=True)
class Camera:
    """A calibrated pinhole camera (OpenCV's conventions): intrinsics in pixels and its pose in the
    world (``rotation``: world from camera, columns its x right, y down, z forward axes)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    position: tuple[float, float, float]
    rotation: tuple[tuple[float, ...], ...]

    @property
    def R(self) -> np.ndarray:
        return np.asarray(self.rotation, np.float64)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (x, y) of world ``points`` (N, 3), OpenCV's convention."""
        p = (np.asarray(points, np.float64) - np.asarray(self.position)) @ self.R  # camera frame
        z = np.maximum(p[:, 2], 1e-9)
        return np.stack([self.fx * p[:, 0] / z + self.cx, self.fy * p[:, 1] / z + self.cy], 1)

    def to_dict(self) -> dict:
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy, "cx": self.cx,
                "cy": self.cy, "position": list(self.position), "rotation": [list(r) for r in self.rotation]}

    def save(self, path: str | os.PathLike) -> None:
        d = self.to_dict()
        rows = ",\n              ".join(json.dumps([round(x, 12) for x in r]) for r in d.pop("rotation"))
        head = ", ".join(f"{json.dumps(k)}: {json.dumps(v)}" for k, v in d.items() if k != "position")
        Path(path).write_text(f'{{{head},\n "position": {json.dumps(d["position"])},\n "rotation": [{rows}]}}\n')


def _numbers(v, shape: tuple[int, ...], what: str, where: str) -> np.ndarray:
    try:
        a = np.asarray(v, np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != shape or not np.isfinite(a).all():
        raise RobotModelError(f"camera file {where}: {what} must be {'x'.join(map(str, shape))} finite numbers, "
                              f"not {str(v)[:60]}")
    return a


def quat_to_matrix(q) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def camera_from_dict(d, where: str) -> Camera:
    """A :class:`Camera` from the camera file's contents (see the module's docstring)."""
    if not isinstance(d, dict):
        raise RobotModelError(f"camera file {where}: expected a mapping of width, height, fx, fy, cx, cy, "
                              "position and rotation")
    unknown = sorted(set(map(str, d)) - CAMERA_KEYS)
    if unknown:
        raise RobotModelError(f"camera file {where}: unknown key {unknown[0]!r} (a camera has "
                              f"{', '.join(sorted(CAMERA_KEYS))})")
    for k in ("width", "height"):
        v = d.get(k)
        if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 16384:
            raise RobotModelError(f"camera file {where}: {k} must be a whole number of pixels, not {v!r}")
    if "K" in d:
        K = _numbers(d["K"], (3, 3), "K", where)
        fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    else:
        missing = [k for k in _INTRINSICS if k not in d]
        if missing:
            raise RobotModelError(f"camera file {where}: no {missing[0]} (give fx, fy, cx, cy, or K)")
        fx, fy, cx, cy = (float(_numbers(d[k], (), k, where)) for k in _INTRINSICS)
    if fx <= 0 or fy <= 0:
        raise RobotModelError(f"camera file {where}: the focal lengths must be positive, not fx={fx:g} fy={fy:g}")
    if "position" not in d:
        raise RobotModelError(f"camera file {where}: no position (the camera's centre in the robot's world, metres)")
    pos = _numbers(d["position"], (3,), "position", where)
    if ("rotation" in d) == ("quaternion" in d):
        raise RobotModelError(f"camera file {where}: give the camera's orientation once, as rotation (3x3, world "
                              "from camera) or as quaternion (w, x, y, z)")
    if "rotation" in d:
        R = _numbers(d["rotation"], (3, 3), "rotation", where)
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-3) or np.linalg.det(R) < 0:
            raise RobotModelError(f"camera file {where}: rotation is not a rotation matrix (orthonormal, det +1)")
        u, _, vt = np.linalg.svd(R)  # the nearest rotation: a file's 4 decimals stay exact enough
        R = u @ vt
    else:
        q = _numbers(d["quaternion"], (4,), "quaternion", where)
        if np.linalg.norm(q) < 1e-6:
            raise RobotModelError(f"camera file {where}: quaternion is zero")
        R = quat_to_matrix(q)
    return Camera(int(d["width"]), int(d["height"]), float(fx), float(fy), float(cx), float(cy),
                  tuple(float(x) for x in pos), tuple(tuple(float(x) for x in r) for r in R))


def load_camera(path: str | os.PathLike) -> Camera:
    """The camera file ``path`` (JSON, or YAML by its suffix); one-line :class:`RobotModelError`s."""
    path = Path(path)
    if not path.is_file():
        raise RobotModelError(f"camera file {path} does not exist")
    text = path.read_bytes().decode("utf-8", "replace")
    try:
        if path.suffix.lower() in (".yaml", ".yml"):
            import yaml

            d = yaml.safe_load(text)
        else:
            d = json.loads(text)
    except Exception as e:  # noqa: BLE001 - JSON's and YAML's own errors: said in one line
        raise RobotModelError(f"camera file {path} does not parse ({str(e).splitlines()[0]})") from None
    return camera_from_dict(d, str(path))


def camera_of_model(model, data, name: str, width: int, height: int) -> Camera:
    """The calibration of a MuJoCo model's fixed camera ``name`` (its ``fovy``, square pixels) for
    images of ``width`` x ``height`` as MuJoCo renders them (the worlds' own cameras)."""
    import mujoco

    cam = model.camera(name).id
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    f = (height / 2) / math.tan(math.radians(float(model.cam_fovy[cam])) / 2)
    axes = data.cam_xmat[cam].reshape(3, 3)  # columns: MuJoCo's x right, y up, z backward
    R = np.stack([axes[:, 0], -axes[:, 1], -axes[:, 2]], 1)
    return Camera(width, height, f, f, (width - 1) / 2, (height - 1) / 2, tuple(map(float, data.cam_xpos[cam])),
                  tuple(tuple(map(float, r)) for r in R))


# ------------------------------------------------------------------------------------ model
def _first_line(e: Exception) -> str:
    text = " ".join(str(e).split("\n")[:2]).strip()
    return text[:200]


class RobotModel:
    """A robot's MJCF or URDF as MuJoCo loads it, posed from one frame's proprioception."""

    def __init__(self, path: str | os.PathLike):
        import mujoco

        self.path = Path(path)
        if not self.path.is_file():
            raise RobotModelError(f"robot model {self.path} does not exist")
        try:
            self.spec = mujoco.MjSpec.from_file(str(self.path))
            model = self.spec.compile()
        except Exception as e:  # noqa: BLE001 - MuJoCo's parse and compile errors
            raise RobotModelError(f"robot model {self.path} does not load in MuJoCo ({_first_line(e)})") from None
        if model.ngeom == 0:
            raise RobotModelError(f"robot model {self.path} has no geoms: nothing to render")
        if model.njnt == 0:
            raise RobotModelError(f"robot model {self.path} has no joints: proprioception cannot move it")
        self.nq = int(model.nq)
        self.floating = int(model.jnt_type[0]) == mujoco.mjtJoint.mjJNT_FREE
        self.joints = [model.joint(j).name or f"joint{j}" for j in range(model.njnt)]
        last = int(model.jnt_bodyid[model.njnt - 1])
        parent = int(model.body_parentid[last])
        self.hand = model.body(parent if parent > 0 and model.njnt > 1 else last).name

    @property
    def default_proprio(self) -> tuple[str, ...]:
        return FLOATING_PROPRIO if self.floating else ARM_PROPRIO


#: metres: the robot's pixels this much farther from the camera than its hand are behind anything it
#: holds (a pan held by its handle reaches about 0.2 m from the fingers, the Panda's base lies 0.5 m back)
BEHIND_HAND = 0.25


class RobotRenderer:
    """Renders the robot alone through ``camera``: per frame its mask (bool, H x W) and where its
    hand is in the image (x, y). One GL context per renderer (one per worker process)."""

    def __init__(self, robot: RobotModel, camera: Camera):
        import mujoco

        from sim.render import CameraRenderer

        spec = robot.spec.copy() if hasattr(robot.spec, "copy") else robot.spec
        R = camera.R
        mj_axes = np.stack([R[:, 0], -R[:, 1], -R[:, 2]], 1)  # MuJoCo's camera: y up, z backward
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, mj_axes.ravel())
        spec.worldbody.add_camera(name="vis2plan_calibrated", pos=list(camera.position), quat=list(q))
        spec.visual.global_.offwidth = max(camera.width, int(spec.visual.global_.offwidth))
        spec.visual.global_.offheight = max(camera.height, int(spec.visual.global_.offheight))
        self.model = spec.compile()
        self.model.vis.quality.shadowsize = 0
        self.model.vis.quality.offsamples = 0
        self.data = mujoco.MjData(self.model)
        self.camera, self.robot = camera, robot
        self._hand = self.model.body(robot.hand).id
        robot_geoms = (self.model.geom_group != OCCLUDER_GROUP).astype(np.int16)
        self._renderer = CameraRenderer(self.model, "vis2plan_calibrated", (camera.width, camera.height), robot_geoms)
        self._renderer.frustum = _frustum(camera)

    def pose(self, qpos: np.ndarray) -> None:
        import mujoco

        self.data.qpos[:] = qpos
        if self.robot.floating:  # a quaternion as recorded (float32) is not quite unit
            q = self.data.qpos[3:7]
            q /= max(np.linalg.norm(q), 1e-9)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def render(self, proprio: np.ndarray, behind: bool = False):
        """``(masks (T, H, W) bool, hand (T, 2) float)`` for proprioception ``proprio`` (T, nq).
        ``behind=True`` adds ``(T, H, W) bool``: the robot's pixels more than :data:`BEHIND_HAND`
        farther from the camera than its hand (the arm's base), which an object the hand holds
        may hide."""
        proprio = np.asarray(proprio, np.float64)
        masks = np.zeros((len(proprio), self.camera.height, self.camera.width), bool)
        far = np.zeros_like(masks) if behind else None
        hand = np.zeros((len(proprio), 3))
        eye, axis = np.asarray(self.camera.position), self.camera.R[:, 2]
        for t, q in enumerate(proprio):
            self.pose(q)
            _, seg, *z = self._renderer.render(self.data, rgb=False, depth=behind)
            masks[t] = seg > 0
            hand[t] = self.data.xpos[self._hand]
            if behind:
                far[t] = masks[t] & (z[0] > (hand[t] - eye) @ axis + BEHIND_HAND)
        xy = self.camera.project(hand)
        return (masks, xy, far) if behind else (masks, xy)

    def close(self) -> None:
        self._renderer.close()


def _frustum(camera: Camera):
    """``frustum(near) -> (centre, half width, bottom, top)`` of OpenCV's intrinsics, for the GL
    projection (an image spans pixel edges -0.5 .. W - 0.5 in OpenCV's pixel coordinates)."""
    W, H, fx, fy, cx, cy = camera.width, camera.height, camera.fx, camera.fy, camera.cx, camera.cy

    def frustum(near: float) -> tuple[float, float, float, float]:
        left, right = -(cx + 0.5) / fx * near, (W - cx - 0.5) / fx * near
        top, bottom = (cy + 0.5) / fy * near, -(H - cy - 0.5) / fy * near
        return (left + right) / 2, (right - left) / 2, bottom, top

    return frustum


# ------------------------------------------------------------------------------------ a dataset's robot
@dataclass
class RobotSource:
    """What ``--robot-model`` / ``--camera`` / ``--proprio`` name, checked (picklable: worker
    processes open their own renderer from it)."""

    model: str
    camera: str
    proprio: tuple[str, ...]

    def to_dict(self) -> dict:
        return {"model": str(Path(self.model).resolve()), "camera": str(Path(self.camera).resolve()),
                "proprio": list(self.proprio)}

    def renderer(self) -> RobotRenderer:
        return RobotRenderer(RobotModel(self.model), load_camera(self.camera))

    def proprioception(self, play, ep: str) -> np.ndarray:
        """(T, nq) of episode ``ep``: the ``proprio`` keys side by side."""
        parts = []
        for k in self.proprio:
            a = np.asarray(play.stream(ep, k), np.float64)
            parts.append(a.reshape(len(a), -1))
        return np.concatenate(parts, 1)


def robot_source(play, model: str, camera: str, proprio: list[str] | None = None) -> RobotSource:
    """The checked robot of a dataset: the model loads, the camera file parses and fits the images,
    the proprioception keys are there and as wide as the model's joint positions. One-line
    :class:`RobotModelError` otherwise, before any work."""
    robot = RobotModel(model)
    cam = load_camera(camera)
    ep = play.episodes[0]
    H, W = play.image(ep, 0).shape[:2]
    if (cam.width, cam.height) != (W, H):
        raise RobotModelError(f"camera file {camera} is for {cam.width}x{cam.height} images, the dataset's are {W}x{H}")
    keys = tuple(proprio) if proprio else robot.default_proprio
    width = 0
    for k in keys:
        if not play.has(ep, k):
            raise RobotModelError(f"{play.path}: {ep} has no {k} (the proprioception --proprio names"
                                  + ("" if proprio else f", by default for {'a floating gripper' if robot.floating else 'an arm'}")
                                  + ")")
        shape = play.stream(ep, k, slice(0, 1)).shape
        if len(shape) > 2 or len(play.stream(ep, k, slice(0, 1))) != 1:
            raise RobotModelError(f"{play.path}: {k} is not one vector per frame ({shape})")
        width += int(np.prod(shape[1:])) if len(shape) > 1 else 1
    if width != robot.nq:
        raise RobotModelError(f"proprioception {'+'.join(keys)} is {width} wide, but robot model {robot.path.name} "
                              f"has {robot.nq} joint positions ({', '.join(robot.joints)}); name the keys with --proprio")
    return RobotSource(str(model), str(camera), keys)


def check_against_box(masks: np.ndarray, box: tuple[int, int, int, int], where: str) -> None:
    """The rendered robot's box must match the marked robot box (x0, y0, x1, y1) within a few
    pixels; otherwise the calibration (or the model, or the proprioception) is wrong."""
    H, W = masks.shape
    tol = max(BOX_TOLERANCE, round(0.04 * max(H, W)))
    if not masks.any():
        raise RobotModelError(f"{where}: the rendered robot is not in the image at all, but the robot is marked at "
                              f"{list(box)}: the camera file or the robot model is wrong")
    ys, xs = np.nonzero(masks)
    got = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
    off = max(abs(a - b) for a, b in zip(got, box))
    if off > tol:
        raise RobotModelError(f"{where}: the rendered robot's box {list(got)} misses the marked robot box {list(box)} "
                              f"by {off} pixels (more than {tol}): the camera file or the robot model is wrong")
