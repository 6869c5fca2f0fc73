"""The MuJoCo kitchen: a Gymnasium-style environment over ``assets/kitchen.xml``.

The scene follows LIBERO's KITCHEN_SCENE9: a flat stove with a knob (its burner glows when on) on
the right, a frying pan in the middle, a white bowl behind the pan and a wooden two-layer shelf on
the left.  A floating parallel-jaw gripper is pulled by a mocap target through a weld; it grasps
with real finger contacts and friction.

Actions are 7-D, applied at 10 Hz: ``[dx, dy, dz, droll, dpitch, dyaw, gripper]``.  The first six
move the mocap target (meters and radians, world frame) and are clipped to ``ACTION_LOW`` /
``ACTION_HIGH``; ``gripper`` is the finger opening command, 1 = fully open, -1 = closed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402  (MUJOCO_GL must be set before the import)

from sim.kitchen import predicates  # noqa: E402
from sim.render import CameraRenderer  # noqa: E402

CONTROL_HZ = 10.0
ACTION_LOW = np.array([-0.04, -0.04, -0.04, -0.3, -0.3, -0.3, -1.0])
ACTION_HIGH = -ACTION_LOW
#: Where the grip site may be commanded (meters).  Keeps the gripper over the table.
WORKSPACE_LOW = np.array([-0.50, -0.34, 0.008])
WORKSPACE_HIGH = np.array([0.50, 0.42, 0.45])
FINGER_MAX = 0.062  # half-opening of the jaws at gripper = 1 (m)
HOME_POS = np.array([0.0, -0.05, 0.30])

#: Instance ids written in ``obs/agentview_segmentation`` (0 is background).
SEGMENTATION_IDS = {"table": 1, "stove": 2, "shelf": 3, "pan": 4, "bowl": 5, "gripper": 6}
#: The objects that change state, in the column order of ``gt/object_states``.
TASK_OBJECTS = ("bowl", "pan", "stove")

_BURNER_OFF = np.array([0.25, 0.25, 0.26, 1.0])
_BURNER_ON = np.array([0.98, 0.36, 0.08, 1.0])
_GRATE_OFF = np.array([0.17, 0.17, 0.18, 1.0])
_GRATE_ON = np.array([0.85, 0.18, 0.05, 1.0])
_LAMP_OFF = np.array([0.30, 0.12, 0.12, 1.0])
_LAMP_ON = np.array([1.0, 0.12, 0.08, 1.0])
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


def model_path() -> str:
    return str(resources.files("sim.kitchen").joinpath("assets/kitchen.xml"))


@dataclass
class Observation:
    """One frame, with the keys of the ``play.h5`` ``obs/`` group."""

    agentview_image: np.ndarray  # (H, W, 3) uint8
    agentview_segmentation: np.ndarray  # (H, W) int16
    robot0_eef_pos: np.ndarray  # (3,) float32
    robot0_eef_quat: np.ndarray  # (4,) float32, w x y z
    robot0_gripper_qpos: np.ndarray  # (2,) float32

    def as_dict(self) -> dict[str, np.ndarray]:
        return dict(self.__dict__)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


def _euler_quat(rpy: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_euler2Quat(out, rpy, "xyz")
    return out


def yaw_of(quat: np.ndarray) -> float:
    """Rotation about the world z axis of a w-x-y-z quaternion."""
    w, x, y, z = quat
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


class KitchenEnv:
    """Gymnasium-style kitchen environment.

    ``reset(seed)`` returns the first observation; ``step(action)`` returns
    ``(obs, reward, terminated, truncated, info)`` with ``info["predicates"]``;
    ``get_state()`` / ``set_state()`` save and restore the exact MuJoCo state.
    """

    def __init__(self, image_size: int = 128, render: bool = True):
        spec_xml = open(model_path()).read()
        if image_size != 128:
            spec_xml = spec_xml.replace('offwidth="128" offheight="128"',
                                        f'offwidth="{image_size}" offheight="{image_size}"')
        self.model = mujoco.MjModel.from_xml_string(spec_xml)
        self.data = mujoco.MjData(self.model)
        self.image_size = image_size
        self.n_substeps = int(round(1.0 / CONTROL_HZ / self.model.opt.timestep))
        m = self.model
        self.layout = predicates.Layout.from_model(m)
        self._mocap = m.body("gripper_target").mocapid[0]
        self._site = m.site("grip_site").id
        self._hand = m.body("gripper").id
        self._fingers = [m.joint("finger_left_joint").qposadr[0], m.joint("finger_right_joint").qposadr[0]]
        self._burner = m.geom("stove_burner").id
        self._grate = m.geom("stove_grate").id
        self._lamp = m.geom("stove_lamp").id
        self._geom_instance = self._instance_lookup()
        self._render = render
        self._renderer = CameraRenderer(m, "agentview", image_size, self._geom_instance) if render else None
        self._state_size = mujoco.mj_stateSize(m, _STATE_SPEC)
        self.rng = np.random.default_rng(0)

    # ----------------------------------------------------------------------------- set-up
    def _instance_lookup(self) -> np.ndarray:
        """geom id -> instance id, by the top-level body each geom belongs to."""
        m = self.model
        lut = np.zeros(m.ngeom, np.int16)
        for g in range(m.ngeom):
            body = m.geom_bodyid[g]
            while m.body_parentid[body] != 0:
                body = m.body_parentid[body]
            name = m.body(body).name
            if name == "gripper_target":
                continue
            lut[g] = SEGMENTATION_IDS.get(name, 0)
        return lut

    def reset(self, seed: int | None = None) -> Observation:
        """Paper's initial state (stove off, pan in the middle, bowl behind it), poses jittered by ``seed``."""
        self.rng = np.random.default_rng(seed)
        m, d, rng = self.model, self.data, self.rng
        mujoco.mj_resetData(m, d)
        lay = self.layout
        pan_xy = lay.pan_home + rng.uniform(-0.01, 0.01, 2)
        bowl_xy = lay.bowl_home + rng.uniform(-0.01, 0.01, 2)
        self._place_free_body("pan", pan_xy, 0.0005, rng.uniform(-0.06, 0.06))
        self._place_free_body("bowl", bowl_xy, 0.0005, rng.uniform(-np.pi, np.pi))
        d.qpos[m.joint("knob_hinge").qposadr[0]] = rng.uniform(0.0, 0.05)
        home = HOME_POS + rng.uniform(-0.02, 0.02, 3)
        d.mocap_pos[self._mocap] = home
        d.mocap_quat[self._mocap] = [1, 0, 0, 0]
        adr = m.joint("gripper_joint").qposadr[0]
        d.qpos[adr:adr + 3] = home
        d.qpos[adr + 3:adr + 7] = [1, 0, 0, 0]
        for a in self._fingers:
            d.qpos[a] = FINGER_MAX
        d.ctrl[:] = FINGER_MAX
        mujoco.mj_forward(m, d)
        # Let the objects settle on their supports before the first frame.
        for _ in range(3 * self.n_substeps):
            mujoco.mj_step(m, d)
        d.time = 0.0
        mujoco.mj_forward(m, d)
        self._update_burner()
        return self.observe()

    def _place_free_body(self, name: str, xy: np.ndarray, z: float, yaw: float) -> None:
        adr = self.model.joint(f"{name}_joint").qposadr[0]
        self.data.qpos[adr:adr + 3] = [xy[0], xy[1], z]
        self.data.qpos[adr + 3:adr + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]

    # ----------------------------------------------------------------------------- stepping
    def step(self, action) -> tuple[Observation, float, bool, bool, dict]:
        """Apply one 7-D action for 1/10 s and return the Gymnasium 5-tuple."""
        self.apply_action(action)
        obs = self.observe()
        return obs, 0.0, False, False, {"predicates": self.predicates()}

    def apply_action(self, action) -> None:
        """Advance the physics by one control step without rendering."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (7,):
            raise ValueError(f"action must have 7 values [dx, dy, dz, droll, dpitch, dyaw, gripper], got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action has a non-finite value: {a}")
        a = np.clip(a, ACTION_LOW, ACTION_HIGH)
        m, d = self.model, self.data
        pos = np.clip(d.mocap_pos[self._mocap] + a[:3], WORKSPACE_LOW, WORKSPACE_HIGH)
        d.mocap_pos[self._mocap] = pos
        if np.any(a[3:6]):
            q = _quat_mul(_euler_quat(a[3:6]), d.mocap_quat[self._mocap])
            d.mocap_quat[self._mocap] = q / np.linalg.norm(q)
        d.ctrl[:] = (a[6] + 1.0) * 0.5 * FINGER_MAX
        for _ in range(self.n_substeps):
            mujoco.mj_step(m, d)
        # mj_step leaves positions-derived quantities one step stale; render what qpos says.
        mujoco.mj_forward(m, d)
        self._update_burner()

    def _update_burner(self) -> None:
        on = predicates.stove_on(self)
        self.model.geom_rgba[self._burner] = _BURNER_ON if on else _BURNER_OFF
        self.model.geom_rgba[self._grate] = _GRATE_ON if on else _GRATE_OFF
        self.model.geom_rgba[self._lamp] = _LAMP_ON if on else _LAMP_OFF

    # ----------------------------------------------------------------------------- observing
    def observe(self) -> Observation:
        d = self.data
        if self._render:
            rgb, seg = self.render()
        else:
            rgb = np.zeros((self.image_size, self.image_size, 3), np.uint8)
            seg = np.zeros((self.image_size, self.image_size), np.int16)
        fingers = d.qpos[self._fingers]
        return Observation(
            agentview_image=rgb,
            agentview_segmentation=seg,
            robot0_eef_pos=d.site_xpos[self._site].astype(np.float32),
            robot0_eef_quat=d.xquat[self._hand].astype(np.float32),
            robot0_gripper_qpos=np.array([fingers[0], -fingers[1]], np.float32),
        )

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """Agentview RGB (H, W, 3) uint8 and instance segmentation (H, W) int16."""
        if self._renderer is None:
            raise RuntimeError("this KitchenEnv was created with render=False")
        return self._renderer.render(self.data)

    # ----------------------------------------------------------------------------- state
    def get_state(self) -> np.ndarray:
        """The full MuJoCo integration state (float64), enough to restore any frame exactly."""
        out = np.empty(self._state_size)
        mujoco.mj_getState(self.model, self.data, out, _STATE_SPEC)
        return out

    def set_state(self, state: np.ndarray) -> None:
        state = np.asarray(state, dtype=np.float64)
        if state.shape != (self._state_size,):
            raise ValueError(f"state has shape {state.shape}, this kitchen needs ({self._state_size},)")
        mujoco.mj_setState(self.model, self.data, state, _STATE_SPEC)
        mujoco.mj_forward(self.model, self.data)
        self._update_burner()

    @property
    def state_size(self) -> int:
        return self._state_size

    # ----------------------------------------------------------------------------- queries
    def predicates(self) -> dict[str, bool]:
        """The scene's predicates, e.g. ``{"stove_on": False, "bowl_on_table": True, ...}``."""
        return predicates.all_predicates(self)

    def object_states(self) -> dict[str, str | None]:
        """Each task object's support state (``None`` while it rests nowhere, e.g. carried)."""
        return predicates.object_states(self)

    def grip_pos(self) -> np.ndarray:
        return self.data.site_xpos[self._site].copy()

    def commanded_pos(self) -> np.ndarray:
        return self.data.mocap_pos[self._mocap].copy()

    def commanded_yaw(self) -> float:
        return yaw_of(self.data.mocap_quat[self._mocap])

    def finger_opening(self) -> float:
        return float(self.data.qpos[self._fingers].sum())

    def body_pos(self, name: str) -> np.ndarray:
        return self.data.body(name).xpos.copy()

    def body_quat(self, name: str) -> np.ndarray:
        return self.data.body(name).xquat.copy()

    def knob_angle(self) -> float:
        return float(self.data.qpos[self.model.joint("knob_hinge").qposadr[0]])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
