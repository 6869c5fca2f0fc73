"""The goal-conditioned policy pi(O_t, O_goal) -> action chunk, as the paper's AdaFlow policy.

A conv encoder shared by the observation and the goal image, the proprioception (end-effector
position and orientation, finger opening) and the object tracks' boxes (the same segmentation that
stands in for detection and tracking in the symbolizer) feed a trunk; a plain regression head
predicts a chunk of 16 actions (8 are executed), or (``head="flow"``) a flow-matching head turns
noise into it.
Chunks are, by default, the end effector's next 16 positions relative to now (with rotation and
gripper commands), executed by steering toward each in turn: position targets do not accumulate
error the way velocity commands do.

Trained on the play data with hindsight goals: the frame H steps ahead, H uniform in
``[horizon_min, horizon_max]``, and (``keyframe_goals`` of the time) the next keyframe, the end of
the transition under way, which is the kind of subgoal Vis2Plan gives the policy.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn

from grounding.data import downsample, remove_robot
from grounding.nets import ConvEncoder, random_shift, to_tensor
from grounding.policy.configuration import DEFAULT_VIEWS, PolicyConfig
from grounding.policy.data import gripper_crop, wrist_view
from grounding.policy.heads import make_head
from grounding.policy.steering import chunk_start, steer

PROPRIO_DIM = 9  # eef pos (3) + eef quat (4) + finger qpos (2)


def _legacy_action_high() -> list[float]:
    """Checkpoints from before the bounds were recorded were all trained in the kitchen."""
    from sim.world import world_class

    return list(world_class("kitchen").action_high)


# ---------------------------------------------------------------- a ConvEncoder split in two
# (the frozen recipe shares an encoder's first convolutions and lets each member train the rest)
def lower(enc: ConvEncoder, x: torch.Tensor, convs: int) -> torch.Tensor:
    """``enc``'s map after its first ``convs`` (1-3) convolutions and their ReLUs, flattened."""
    if enc.keypoints is not None:
        raise ValueError("an encoder with keypoints cannot be split between its convolutions")
    return enc.conv[:2 * convs](x).flatten(1)


def upper(enc: ConvEncoder, h: torch.Tensor, convs: int) -> torch.Tensor:
    """``enc``'s features from :func:`lower`'s flattened map: its remaining convolutions and its linear layer."""
    return enc.fc(enc.conv[2 * convs:](h.unflatten(1, map_shape(enc, convs))))


def map_shape(enc: ConvEncoder, convs: int) -> tuple[int, int, int]:
    """(channels, height, width) of ``enc``'s map after its first ``convs`` convolutions."""
    c = enc.conv[2 * (convs - 1)].out_channels
    size = enc.input_size  # set by PolicyNet
    for i in range(convs):
        conv = enc.conv[2 * i]
        size = (size + 2 * conv.padding[0] - conv.kernel_size[0]) // conv.stride[0] + 1
    return c, size, size


class PolicyNet(nn.Module):
    def __init__(self, cfg: PolicyConfig, box_dim: int):
        super().__init__()
        self.cfg = cfg
        self.box_dim = box_dim
        k = cfg.keypoints
        self.encoder = ConvEncoder(cfg.image_size, cfg.width, 128, k) if cfg.use_images else None
        self.crop_encoder = ConvEncoder(cfg.crop_size, cfg.width, 64, k) if cfg.use_images and cfg.crop_size else None
        for enc, size in ((self.encoder, cfg.image_size), (self.crop_encoder, cfg.crop_size)):
            if enc is not None:
                enc.input_size = size  # where map_shape starts from
        cond_in = ((128 * 2 if cfg.use_images else 0) + (64 if self.crop_encoder is not None else 0)
                   + PROPRIO_DIM + 2 * box_dim)
        self.trunk = nn.Sequential(nn.Linear(cond_in, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU())
        a = cfg.chunk * 7
        self.act_dim = a
        self.head = make_head(cfg, 256, a)

    def feature_dims(self, convs: int = 4) -> tuple[int, int, int]:
        """The widths of :meth:`encode`'s parts (the observation's, the goal's, the close-up's):
        the encoders' features (``convs`` 4), or their flattened maps after ``convs`` convolutions."""
        if self.encoder is None:
            return 0, 0, 0

        def width(enc):
            return 0 if enc is None else enc.dim if convs >= 4 else int(np.prod(map_shape(enc, convs)))

        return width(self.encoder), width(self.encoder), width(self.crop_encoder)

    def encode(self, obs, goal, crop=None, convs: int = 4) -> torch.Tensor | None:
        """The images' features (n, sum of :meth:`feature_dims`): observation, goal, close-up
        (None for a policy without images); ``convs`` < 4: each encoder's flattened map after its
        first ``convs`` convolutions instead, which :meth:`finish` turns into the features."""
        if self.encoder is None:
            return None

        def run(enc, x):
            return enc(x) if convs >= 4 else lower(enc, x, convs)

        f = run(self.encoder, torch.cat([obs, goal]))
        parts = [f[: len(obs)], f[len(obs):]]
        if self.crop_encoder is not None:
            parts.append(run(self.crop_encoder, crop))
        return torch.cat(parts, 1)

    def finish(self, maps: torch.Tensor | None, convs: int) -> torch.Tensor | None:
        """:meth:`encode`'s features from its output with the same ``convs`` (4: as they are)."""
        if maps is None or convs >= 4:
            return maps
        d_obs, d_goal, _ = self.feature_dims(convs)
        f = upper(self.encoder, torch.cat([maps[:, :d_obs], maps[:, d_obs:d_obs + d_goal]]), convs)
        parts = [f[: len(maps)], f[len(maps):]]
        if self.crop_encoder is not None:
            parts.append(upper(self.crop_encoder, maps[:, d_obs + d_goal:], convs))
        return torch.cat(parts, 1)

    def condition_from(self, features, proprio, box_obs, box_goal) -> torch.Tensor:
        """The trunk's condition from :meth:`encode`'s features (None: no images) and the vectors."""
        parts = ([] if features is None else [features]) + [proprio, box_obs, box_goal]
        return self.trunk(torch.cat(parts, 1))

    def condition(self, obs, goal, proprio, box_obs, box_goal, crop=None) -> torch.Tensor:
        return self.condition_from(self.encode(obs, goal, crop), proprio, box_obs, box_goal)

    def loss(self, c: torch.Tensor, target: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        return self.head.loss(c, target, gen)

    def sample(self, c: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        return self.head.sample(c, gen)


class Policy:
    """Inference: observation + goal image -> the next ``execute`` actions (de-normalized)."""

    def __init__(self, ckpt: dict, seed: int = 0, views: int = DEFAULT_VIEWS, carry_m: float = 0.0,
                 workspace: tuple[np.ndarray, np.ndarray] | None = None):
        """``views`` > 1: each chunk is the mean of the predictions for the images as they are and
        ``views - 1`` copies shifted at random by up to the training augmentation's ``shift`` pixels
        (test-time augmentation: a grasp then rests less on where one pixel edge falls).
        ``carry_m`` > 0: a position chunk's targets start from the last chunk's last target, not
        from where the hand is, up to this many metres away from it (see :meth:`actions`).
        ``workspace`` (low, high): a position chunk's targets are kept in that box (refused for a
        policy of delta chunks, which has no targets)."""
        if views < 1:
            raise ValueError(f"views must be at least 1, not {views}")
        if not carry_m >= 0:
            raise ValueError(f"carry_m must be at least 0, not {carry_m}")
        self.views = int(views)
        self.carry_m = float(carry_m)
        #: (low, high) corners of the box a position target is kept in (None: unbounded)
        self.workspace = None if workspace is None else (np.asarray(workspace[0], float), np.asarray(workspace[1], float))
        self._target: np.ndarray | None = None  # the last position target steered to (carry_m > 0)
        # checkpoints from before robot-free goals were trained on goals with the robot in them (and
        # had no crop or keypoints): what a checkpoint does not say is what it was trained without
        cfg = PolicyConfig(**{"robot_free_goals": False, "crop_size": 0, "keypoints": 0, "encoder": "end-to-end",
                              "frozen_convs": 4, **ckpt["config"]})
        self.cfg = cfg
        if self.workspace is not None and cfg.action_space != "position":
            # a delta chunk has no target to keep in a box: refused rather than silently unbounded
            raise ValueError(f"a workspace bound needs a policy of position chunks; this one predicts "
                             f"{cfg.action_space} chunks")
        # the action bounds it was trained with
        self.high = np.asarray(cfg.action_high or _legacy_action_high(), dtype=float)
        box_dim = int(ckpt["box_dim"]) // 2
        # an ensemble's members (PolicyConfig.ensemble) act on the mean of their chunks
        self.nets = []
        for state in [ckpt["state_dict"], *ckpt.get("members", [])]:
            net = PolicyNet(cfg, box_dim)
            net.load_state_dict(state)
            self.nets.append(net.eval())
        self.net = self.nets[0]
        self.gen = torch.Generator().manual_seed(seed)
        self.view_gen = torch.Generator().manual_seed(seed + 1)
        self._grip: float | None = None  # the gripper command held (gripper_hold > 0)
        self.metrics = ckpt.get("metrics", {})

    def goal_image(self, rgb: np.ndarray, seg: np.ndarray | None, robot_ids: list[int]) -> np.ndarray:
        """A goal image as the policy was trained to see it: its size, the robot painted out if so."""
        if self.cfg.robot_free_goals and seg is not None and robot_ids:
            rgb = remove_robot(rgb, seg, robot_ids)
        return downsample(rgb, self.cfg.image_size)

    def reseed(self, seed: int) -> None:
        """A new trial: the samplers seeded, the gripper command held so far forgotten."""
        self.gen = torch.Generator().manual_seed(seed)
        self.view_gen = torch.Generator().manual_seed(seed + 1)
        self._grip = None
        self.forget_motion()

    def forget_motion(self) -> None:
        """The chunks so far no longer go on (a new trial, or the hand moved by something else, as
        the closed loop's withdrawal): the next chunk's targets start from where the hand is."""
        self._target = None

    def _gripper(self, g: float) -> float:
        """The gripper command for the prediction ``g`` (``gripper_hold``: +-1 with hysteresis)."""
        hold = self.cfg.gripper_hold
        if hold <= 0:
            return float(g)
        if self._grip is None or (g * self._grip < 0 and abs(g) > hold):
            self._grip = 1.0 if g > 0 else -1.0
        return self._grip

    def _views(self, x: torch.Tensor | None) -> torch.Tensor | None:
        if x is None or self.views == 1:
            return x
        out = random_shift(x.repeat(self.views, 1, 1, 1), self.cfg.shift, self.view_gen)
        out[0] = x[0]  # the first view is the image itself
        return out

    def crop(self, rgb: np.ndarray, seg: np.ndarray, robot: list[int], obs=None) -> np.ndarray | None:
        """The close-up the policy was trained with (None if it uses none): the wrist camera's
        image in the observation ``obs``, or the crop of ``rgb`` around the gripper."""
        if not self.cfg.crop_size:
            return None
        if self.cfg.wrist_camera:
            key = self.cfg.wrist_camera.removeprefix("obs/")
            if obs is None or getattr(obs, key, None) is None:
                raise ValueError(f"this policy sees the wrist camera {key}, which the observation lacks")
            return wrist_view(getattr(obs, key), self.cfg.crop_size)
        return gripper_crop(rgb, seg, robot, self.cfg.crop_window, self.cfg.crop_size)

    def chunk(self, obs64: np.ndarray, goal64: np.ndarray, proprio: np.ndarray, box_obs: np.ndarray,
              box_goal: np.ndarray, crop: np.ndarray | None = None) -> np.ndarray:
        """The raw predicted chunk (chunk, 7), de-normalized: the mean over the ensemble's members
        of each one's mean over its views (views drawn afresh for every member, or once for all
        when they share a frozen encoder)."""
        if self.net.crop_encoder is not None and crop is None:
            raise ValueError("this policy needs the gripper close-up (Policy.crop) of the observation")
        def vec(v):  # one row per view
            return torch.from_numpy(np.asarray(v, np.float32)[None]).repeat(self.views, 1)

        def images():  # the views drawn afresh
            return (self._views(to_tensor(obs64[None])), self._views(to_tensor(goal64[None])),
                    self._views(to_tensor(crop[None])) if crop is not None else None)

        chunks = []
        frozen = self.cfg.encoder == "frozen"
        convs = self.cfg.frozen_convs
        with torch.no_grad():
            # members that share one frozen encoder (or its first convolutions: the "frozen"
            # recipe) see the same features of it
            shared = self.net.encode(*images(), convs=convs) if frozen else None
            for net in self.nets:
                f = net.finish(shared, convs) if frozen else net.encode(*images())
                c = net.condition_from(f, vec(proprio), vec(box_obs), vec(box_goal))
                chunks.append(net.sample(c, self.gen).mean(0))
        chunk = torch.stack(chunks).mean(0).numpy().reshape(self.cfg.chunk, 7)
        out = np.clip(chunk, -1, 1) * self.high
        if self.cfg.action_space == "position":
            out[:, :3] = chunk[:, :3] * self.cfg.position_scale
        return out

    def actions(self, obs64, goal64, proprio, box_obs, box_goal, eef_now, crop=None):
        """Generator of the ``execute`` actions of one chunk; ``eef_now()`` reads the end effector
        between steps (position chunks steer toward each predicted position in turn).

        A steered hand lags its target while it moves (by about a step's motion over the gain); a
        chunk whose targets start from where the hand is drops the last chunk's lag, so each chunk
        falls short of the motion it predicts by that much: with ``carry_m`` the targets go on from
        the last chunk's last target instead (at most ``carry_m`` from the hand, so that a blocked
        hand does not wind its target up)."""
        chunk = self.chunk(obs64, goal64, proprio, box_obs, box_goal, crop)
        start = chunk_start(proprio[:3], self._target, self.carry_m)
        for k in range(self.cfg.execute):
            a = chunk[k].copy()
            if self.cfg.action_space == "position":
                self._target = start + chunk[k, :3]
                if self.workspace is not None:
                    self._target = np.clip(self._target, *self.workspace)
                a[:3] = steer(self._target, eef_now(), self.cfg.position_gain, self.high)
            a[6] = self._gripper(a[6])
            yield a

    def act(self, obs64, goal64, proprio, box_obs, box_goal, crop=None) -> np.ndarray:
        """The chunk's executed actions computed open loop (position chunks as differences)."""
        chunk = self.chunk(obs64, goal64, proprio, box_obs, box_goal, crop)[: self.cfg.execute]
        if self.cfg.action_space == "position":
            pos = np.vstack([np.zeros(3), chunk[:, :3]])
            chunk[:, :3] = np.clip(np.diff(pos, axis=0) * self.cfg.position_gain, -self.high[:3], self.high[:3])
        chunk[:, 6] = [self._gripper(g) for g in chunk[:, 6]]
        return chunk
