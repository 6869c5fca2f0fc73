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

import io
import time
from dataclasses import asdict, dataclass
from typing import Callable

import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from grounding.config import DEFAULT_VIEWS, PolicyConfig  # noqa: F401  (re-exported: their home before)
from grounding.data import FrameStore, downsample, remove_robot, split_episodes
from grounding.nets import ConvEncoder, random_shift, to_tensor
from sim.kitchen import ACTION_HIGH

PROPRIO_DIM = 9  # eef pos (3) + eef quat (4) + finger qpos (2)
class PolicyNet(nn.Module):
    def __init__(self, cfg: PolicyConfig, box_dim: int):
        super().__init__()
        self.cfg = cfg
        self.box_dim = box_dim
        k = cfg.keypoints
        self.encoder = ConvEncoder(cfg.image_size, cfg.width, 128, k) if cfg.use_images else None
        self.crop_encoder = ConvEncoder(cfg.crop_size, cfg.width, 64, k) if cfg.use_images and cfg.crop_size else None
        cond_in = ((128 * 2 if cfg.use_images else 0) + (64 if self.crop_encoder is not None else 0)
                   + PROPRIO_DIM + 2 * box_dim)
        self.trunk = nn.Sequential(nn.Linear(cond_in, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU())
        a = cfg.chunk * 7
        self.act_dim = a
        if cfg.head == "flow":
            self.head = nn.Sequential(nn.Linear(256 + a + 16, 512), nn.ReLU(), nn.Linear(512, 512), nn.ReLU(),
                                      nn.Linear(512, a))
        elif cfg.head == "regression":
            self.head = nn.Sequential(nn.Linear(256, 512), nn.ReLU(), nn.Linear(512, a))
        else:
            raise ValueError(f"unknown policy head {cfg.head!r}; use flow or regression")

    def condition(self, obs, goal, proprio, box_obs, box_goal, crop=None) -> torch.Tensor:
        if self.encoder is None:
            return self.trunk(torch.cat([proprio, box_obs, box_goal], 1))
        f = self.encoder(torch.cat([obs, goal]))
        parts = [f[: len(obs)], f[len(obs):]]
        if self.crop_encoder is not None:
            parts.append(self.crop_encoder(crop))
        return self.trunk(torch.cat(parts + [proprio, box_obs, box_goal], 1))

    @staticmethod
    def _time_embedding(tau: torch.Tensor) -> torch.Tensor:
        freqs = torch.arange(8, dtype=torch.float32) + 1.0
        ang = tau[:, None] * freqs[None] * np.pi
        return torch.cat([torch.sin(ang), torch.cos(ang)], 1)

    def velocity(self, c: torch.Tensor, x: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([c, x, self._time_embedding(tau)], 1))

    def loss(self, c: torch.Tensor, target: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        if self.cfg.head == "regression":
            return F.mse_loss(self.head(c), target)
        n = len(c)
        x0 = torch.randn(n, self.act_dim, generator=gen)
        tau = torch.rand(n, generator=gen)
        xt = (1 - tau[:, None]) * x0 + tau[:, None] * target
        return F.mse_loss(self.velocity(c, xt, tau), target - x0)

    def sample(self, c: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        if self.cfg.head == "regression":
            return self.head(c)
        x = torch.randn(len(c), self.act_dim, generator=gen)
        k = self.cfg.flow_steps
        for i in range(k):
            tau = torch.full((len(c),), i / k)
            x = x + self.velocity(c, x, tau) / k
        return x


# ------------------------------------------------------------------------------ data
def gripper_crop(rgb: np.ndarray, seg: np.ndarray, robot: list[int], window: int, size: int) -> np.ndarray:
    """A ``window`` x ``window`` close-up of the full frame around the robot (the lower half of its
    mask, where the fingers are), at ``size`` x ``size``; the image centre when it is not visible."""
    H, W = seg.shape
    ys, xs = np.nonzero(np.isin(seg, robot))
    if len(ys):
        cy = int(np.percentile(ys, 75))
        cx = int(np.median(xs[ys >= np.percentile(ys, 50)]))
    else:
        cy, cx = H // 2, W // 2
    y0 = int(np.clip(cy - window // 2, 0, H - window))
    x0 = int(np.clip(cx - window // 2, 0, W - window))
    return cv2.resize(rgb[y0:y0 + window, x0:x0 + window], (size, size), interpolation=cv2.INTER_AREA)


def robot_ids(segmentation_ids: dict[str, int]) -> list[int]:
    """The segmentation ids of the robot (the floating gripper; a LIBERO-style arm as ``robot``)."""
    return [segmentation_ids[k] for k in ("gripper", "robot") if k in segmentation_ids]


def boxes_from_segmentation(seg: np.ndarray, ids: list[int]) -> np.ndarray:
    """(T, H, W) instance ids -> (T, 4 * objects): per object centre x, y and size w, h in [0, 1]
    (zeros where the object is not visible)."""
    T, H, W = seg.shape
    out = np.zeros((T, 4 * len(ids)), np.float32)
    for k, i in enumerate(ids):
        m = seg == i
        rows, cols = m.any(2), m.any(1)
        vis = rows.any(1)
        y0 = rows.argmax(1)
        y1 = H - rows[:, ::-1].argmax(1)
        x0 = cols.argmax(1)
        x1 = W - cols[:, ::-1].argmax(1)
        out[vis, 4 * k] = (x0 + x1)[vis] / (2 * W)
        out[vis, 4 * k + 1] = (y0 + y1)[vis] / (2 * H)
        out[vis, 4 * k + 2] = (x1 - x0)[vis] / W
        out[vis, 4 * k + 3] = (y1 - y0)[vis] / H
    return out


@dataclass
class PolicyData:
    """Everything the policy trains on, aligned with a FrameStore's frame indices."""

    store: FrameStore  # images at the policy's size
    actions: np.ndarray  # (N, 7) normalized to [-1, 1]
    proprio: np.ndarray  # (N, 9)
    boxes: np.ndarray  # (N, 4 * objects)
    next_keyframe: np.ndarray | None = None  # (N,) frame index of the next keyframe after each frame
    goal_store: FrameStore | None = None  # goal images (the robot painted out); None: ``store``
    crops: np.ndarray | None = None  # (N, crop, crop, 3) close-ups of the gripper

    POSITION_SCALE = 0.3  # m: normalizes future end-effector displacements

    @classmethod
    def load(cls, play, store: FrameStore, objects: list[str], graph=None, progress=None,
             goal_store: FrameStore | None = None, crop: tuple[int, int] | None = None) -> "PolicyData":
        """``crop``: (window, size) of the gripper close-ups, None for none."""
        ids = [play.segmentation_ids[o] for o in objects]
        robot = robot_ids(play.segmentation_ids)
        acts, props, boxes, crops = [], [], [], []
        for k, ep in enumerate(play.episodes):
            acts.append(play.actions(ep) / ACTION_HIGH)
            p = play.proprio(ep)
            props.append(np.concatenate([p["eef_pos"], p["eef_quat"], p["gripper_qpos"]], 1))
            T = play.num_samples(ep)
            for s in range(0, T, 256):
                seg = play.segmentation(ep, slice(s, s + 256))
                boxes.append(boxes_from_segmentation(seg, ids))
                if crop:
                    rgb = play.images(ep, slice(s, s + 256))
                    crops.append(np.stack([gripper_crop(im, m, robot, *crop) for im, m in zip(rgb, seg)]))
            if progress:
                progress(k + 1, len(play.episodes))
        nxt = None
        if graph is not None:
            nxt = np.repeat(store.offsets[1:] - 1, np.diff(store.offsets))  # default: the episode's end
            by_ep: dict[str, list[int]] = {}
            for k in graph.keyframes:
                by_ep.setdefault(k.episode, []).append(k.t)
            for e, ep in enumerate(store.episodes):
                base = int(store.offsets[e])
                ts = sorted(by_ep.get(ep, []))
                prev = 0
                for t in ts:
                    nxt[base + prev: base + t] = base + t  # frames before keyframe t aim at it
                    prev = t
        return cls(store, np.concatenate(acts).astype(np.float32), np.concatenate(props).astype(np.float32),
                   np.concatenate(boxes), nxt, goal_store, np.concatenate(crops) if crops else None)


def _sample(data: PolicyData, idx: np.ndarray, cfg: PolicyConfig, rng: np.random.Generator):
    store = data.store
    ep = np.searchsorted(store.offsets, idx, side="right") - 1
    end = store.offsets[ep + 1] - 1
    H = rng.integers(cfg.horizon_min, cfg.horizon_max + 1, size=len(idx))
    goal = np.minimum(idx + H, end)
    if data.next_keyframe is not None and cfg.keyframe_goals > 0:
        use = rng.random(len(idx)) < cfg.keyframe_goals
        goal = np.where(use, data.next_keyframe[idx], goal)
    steps = np.minimum(idx[:, None] + np.arange(cfg.chunk)[None], end[:, None])  # repeat the last action at the end
    chunk = data.actions[steps].copy()  # (n, chunk, 7)
    if cfg.action_space == "position":
        future = np.minimum(steps + 1, end[:, None])
        disp = data.proprio[future, :3] - data.proprio[idx, None, :3]
        chunk[:, :, :3] = disp / PolicyData.POSITION_SCALE
    return goal, chunk.reshape(len(idx), -1)


def _batch_tensors(data: PolicyData, idx, goal, cfg, gen, augment: bool):
    obs = to_tensor(data.store.images[idx])
    g = to_tensor((data.goal_store or data.store).images[goal])
    crop = to_tensor(data.crops[idx]) if data.crops is not None else None
    if augment:
        obs, g = random_shift(obs, cfg.shift, gen), random_shift(g, cfg.shift, gen)
        if crop is not None:
            crop = random_shift(crop, cfg.shift, gen)
    return (obs, g, torch.from_numpy(data.proprio[idx]), torch.from_numpy(data.boxes[idx]),
            torch.from_numpy(data.boxes[goal]), crop)


@dataclass
class TrainedPolicy:
    net: PolicyNet
    cfg: PolicyConfig
    metrics: dict
    losses: list[float]


def train_policy(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None) -> TrainedPolicy:
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    store = data.store
    train_eps, val_eps = split_episodes(len(store.episodes), cfg.val_fraction, cfg.seed)
    train_idx = np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in train_eps])
    net = PolicyNet(cfg, data.boxes.shape[1])
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, cfg.lr, total_steps=cfg.steps, pct_start=0.05)
    losses = []
    t0 = time.perf_counter()
    net.train()
    for step in range(cfg.steps):
        idx = rng.choice(train_idx, cfg.batch)
        goal, target = _sample(data, idx, cfg, rng)
        c = net.condition(*_batch_tensors(data, idx, goal, cfg, gen, True))
        loss = net.loss(c, torch.from_numpy(target), gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(loss.item())
        if progress and (step % 25 == 0 or step == cfg.steps - 1):
            progress("policy", step + 1, cfg.steps, float(np.mean(losses[-25:])))
    net.eval()
    metrics = {"train_s": time.perf_counter() - t0}
    if len(val_eps):  # held-out action error of the first executed actions
        val_idx = np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in val_eps])
        idx = rng.choice(val_idx, min(1024, len(val_idx)), replace=False)
        goal, target = _sample(data, idx, cfg, rng)
        with torch.no_grad():
            pred = net.sample(net.condition(*_batch_tensors(data, idx, goal, cfg, gen, False)), gen).numpy()
        k = cfg.execute * 7
        err = np.abs(pred[:, :k] - target[:, :k]).reshape(-1, cfg.execute, 7).mean((0, 1))
        metrics.update(val_mae_per_dim=[float(v) for v in err], val_mae=float(err.mean()),
                       val_episodes=[store.episodes[e] for e in val_eps])
    return TrainedPolicy(net, cfg, metrics, losses)


def policy_bytes(tp: TrainedPolicy) -> bytes:
    buf = io.BytesIO()
    torch.save({"kind": "policy", "config": asdict(tp.cfg), "state_dict": tp.net.state_dict(),
                "box_dim": 2 * tp.net.box_dim,
                "metrics": tp.metrics,
                "losses": tp.losses}, buf)
    return buf.getvalue()


class Policy:
    """Inference: observation + goal image -> the next ``execute`` actions (de-normalized)."""

    def __init__(self, ckpt: dict, seed: int = 0, views: int = DEFAULT_VIEWS):
        """``views`` > 1: each chunk is the mean of the predictions for the images as they are and
        ``views - 1`` copies shifted at random by up to the training augmentation's ``shift`` pixels
        (test-time augmentation: a grasp then rests less on where one pixel edge falls)."""
        if views < 1:
            raise ValueError(f"views must be at least 1, not {views}")
        self.views = int(views)
        # checkpoints from before robot-free goals were trained on goals with the robot in them (and
        # had no crop or keypoints): what a checkpoint does not say is what it was trained without
        cfg = PolicyConfig(**{"robot_free_goals": False, "crop_size": 0, "keypoints": 0, **ckpt["config"]})
        self.cfg = cfg
        box_dim = int(ckpt["box_dim"]) // 2
        self.net = PolicyNet(cfg, box_dim)
        self.net.load_state_dict(ckpt["state_dict"])
        self.net.eval()
        self.gen = torch.Generator().manual_seed(seed)
        self.view_gen = torch.Generator().manual_seed(seed + 1)
        self.metrics = ckpt.get("metrics", {})

    def goal_image(self, rgb: np.ndarray, seg: np.ndarray | None, robot_ids: list[int]) -> np.ndarray:
        """A goal image as the policy was trained to see it: its size, the robot painted out if so."""
        if self.cfg.robot_free_goals and seg is not None and robot_ids:
            rgb = remove_robot(rgb, seg, robot_ids)
        return downsample(rgb, self.cfg.image_size)

    def reseed(self, seed: int) -> None:
        self.gen = torch.Generator().manual_seed(seed)
        self.view_gen = torch.Generator().manual_seed(seed + 1)

    def _views(self, x: torch.Tensor | None) -> torch.Tensor | None:
        if x is None or self.views == 1:
            return x
        out = random_shift(x.repeat(self.views, 1, 1, 1), self.cfg.shift, self.view_gen)
        out[0] = x[0]  # the first view is the image itself
        return out

    def crop(self, rgb: np.ndarray, seg: np.ndarray, robot: list[int]) -> np.ndarray | None:
        """The gripper close-up the policy was trained with (None if it uses none)."""
        if not self.cfg.crop_size:
            return None
        return gripper_crop(rgb, seg, robot, self.cfg.crop_window, self.cfg.crop_size)

    def chunk(self, obs64: np.ndarray, goal64: np.ndarray, proprio: np.ndarray, box_obs: np.ndarray,
              box_goal: np.ndarray, crop: np.ndarray | None = None) -> np.ndarray:
        """The raw predicted chunk (chunk, 7), de-normalized."""
        if self.net.crop_encoder is not None and crop is None:
            raise ValueError("this policy needs the gripper close-up (Policy.crop) of the observation")
        def vec(v):  # one row per view
            return torch.from_numpy(np.asarray(v, np.float32)[None]).repeat(self.views, 1)

        with torch.no_grad():
            c = self.net.condition(self._views(to_tensor(obs64[None])), self._views(to_tensor(goal64[None])),
                                   vec(proprio), vec(box_obs), vec(box_goal),
                                   self._views(to_tensor(crop[None])) if crop is not None else None)
            chunk = self.net.sample(c, self.gen).mean(0).numpy().reshape(self.cfg.chunk, 7)
        out = np.clip(chunk, -1, 1) * ACTION_HIGH
        if self.cfg.action_space == "position":
            out[:, :3] = chunk[:, :3] * PolicyData.POSITION_SCALE
        return out

    def actions(self, obs64, goal64, proprio, box_obs, box_goal, eef_now, crop=None):
        """Generator of the ``execute`` actions of one chunk; ``eef_now()`` reads the end effector
        between steps (position chunks steer toward each predicted position in turn)."""
        chunk = self.chunk(obs64, goal64, proprio, box_obs, box_goal, crop)
        start = np.asarray(proprio[:3], np.float64)
        for k in range(self.cfg.execute):
            a = chunk[k].copy()
            if self.cfg.action_space == "position":
                a[:3] = np.clip(start + chunk[k, :3] - eef_now(), -ACTION_HIGH[:3], ACTION_HIGH[:3])
            yield a

    def act(self, obs64, goal64, proprio, box_obs, box_goal, crop=None) -> np.ndarray:
        """The chunk's executed actions computed open loop (position chunks as differences)."""
        chunk = self.chunk(obs64, goal64, proprio, box_obs, box_goal, crop)[: self.cfg.execute]
        if self.cfg.action_space == "position":
            pos = np.vstack([np.zeros(3), chunk[:, :3]])
            chunk[:, :3] = np.clip(np.diff(pos, axis=0), -ACTION_HIGH[:3], ACTION_HIGH[:3])
        return chunk
