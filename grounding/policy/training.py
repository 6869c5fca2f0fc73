"""Training the policy on play data with hindsight goals, held-out action error, checkpoints."""

from __future__ import annotations

import copy
import hashlib
import io
import json
import multiprocessing as mp
import queue
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from grounding.config import ACTION_SPACES, POLICY_ENCODERS
from grounding.data import code_bytes, split_episodes, write_whole
from grounding.nets import fit, one_cycle, shifted
from grounding.policy.configuration import PolicyConfig
from grounding.policy.data import PolicyData
from grounding.policy.modeling import PolicyNet, lower

#: the code that trains the pretrained encoder, in its cache key (a changed network, loss or
#: sampling trains anew, an edited comment or docstring does not; the inputs' making need not be
#: here: the key covers the arrays themselves)
_SOURCE = hashlib.sha1(b"".join(code_bytes(Path(__file__).parent / f)
                                for f in ("training.py", "modeling.py", "heads.py", "configuration.py"))
                       + code_bytes(Path(__file__).parents[1] / "nets.py")).hexdigest()


#: a chunk is still (``PolicyConfig.still_chunks``) when the hand stays within STILL_M metres of where
#: it began, every wrist command is under STILL_ROTATION of its range and the gripper command keeps its
#: sign; a wrist twisting a knob with the fingers shut moves the hand little, but turns
STILL_M, STILL_ROTATION = 0.005, 0.05


def still_frames(data: PolicyData, chunk: int) -> np.ndarray:
    """(N,) whether each frame's chunk of ``chunk`` actions is still (see :data:`STILL_M`); worked
    out once per ``data`` and chunk (every member of an ensemble asks)."""
    memo = data.__dict__.setdefault("_still_frames", {})
    if chunk not in memo:
        memo[chunk] = _still_frames(data, chunk)
    return memo[chunk]


def _still_frames(data: PolicyData, chunk: int) -> np.ndarray:
    store = data.store
    idx = np.arange(len(data.actions))
    end = np.repeat(store.offsets[1:] - 1, np.diff(store.offsets))
    steps = np.minimum(idx[:, None] + np.arange(chunk)[None], end[:, None])
    future = np.minimum(steps + 1, end[:, None])
    moved = np.linalg.norm(data.proprio[future, :3] - data.proprio[idx, None, :3], axis=2).max(1)
    acts = data.actions[steps]  # (N, chunk, 7), scaled to the world's bounds
    grip = np.sign(acts[:, :, 6])
    return (moved < STILL_M) & (np.abs(acts[:, :, 3:6]).max((1, 2)) < STILL_ROTATION) & (grip == grip[:, :1]).all(1)


def training_frames(data: PolicyData, episodes, cfg: PolicyConfig) -> np.ndarray:
    """The frames of ``episodes`` that training samples draw from: all of them, but for the still
    chunks beyond the share ``cfg.still_chunks`` kept (which ones, by ``cfg.seed``)."""
    store = data.store
    idx = np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in episodes])
    if cfg.still_chunks >= 1.0:
        return idx
    still = still_frames(data, cfg.chunk)[idx]
    keep = np.random.default_rng([cfg.seed, 7]).random(len(idx)) < cfg.still_chunks
    return idx[~still | keep]


def sample_targets(data: PolicyData, idx: np.ndarray, cfg: PolicyConfig, rng: np.random.Generator):
    """Training goals and targets of frames ``idx``: each frame's goal frame (a keyframe or a frame
    10-120 steps on, by ``cfg``) and its chunk of actions flattened, (n,) and (n, chunk * 7)."""
    store = data.store
    ep = np.searchsorted(store.offsets, idx, side="right") - 1
    end = store.offsets[ep + 1] - 1
    H = rng.integers(cfg.horizon_min, cfg.horizon_max + 1, size=len(idx))
    goal = np.minimum(idx + H, end)
    if data.next_keyframe is not None and cfg.keyframe_goals > 0:
        use = rng.random(len(idx)) < cfg.keyframe_goals
        goal = np.where(use, data.next_keyframe[idx], goal)
        if cfg.cross_episode_goals > 0 and data.next_node is not None:
            # the same node's keyframe from any episode: a subgoal image as the grounding picks one
            node = data.next_node[idx]
            swap = use & (node >= 0) & (rng.random(len(idx)) < cfg.cross_episode_goals)
            for i in np.nonzero(swap)[0]:
                frames = data.node_frames[node[i]]
                goal[i] = frames[rng.integers(len(frames))]
    steps = np.minimum(idx[:, None] + np.arange(cfg.chunk)[None], end[:, None])  # repeat the last action at the end
    chunk = data.actions[steps].copy()  # (n, chunk, 7)
    if cfg.action_space == "position":
        future = np.minimum(steps + 1, end[:, None])
        disp = data.proprio[future, :3] - data.proprio[idx, None, :3]
        chunk[:, :, :3] = disp / cfg.position_scale
    return goal, chunk.reshape(len(idx), -1)


def batch_inputs(data: PolicyData, idx, goal, cfg, gen, augment: bool):
    """The network's inputs for frames ``idx`` with goals ``goal`` (images randomly shifted by
    ``cfg.shift`` pixels when ``augment``)."""
    pad = cfg.shift if augment else 0
    obs = shifted(data.store.images[idx], pad, gen)
    g = shifted((data.goal_store or data.store).images[goal], pad, gen)
    crop = shifted(data.crops[idx], pad, gen) if data.crops is not None else None
    return _on(cfg, obs, g, torch.from_numpy(data.proprio[idx]), torch.from_numpy(data.boxes[idx]),
               torch.from_numpy(data.boxes[goal]), crop)


def _vectors(data: PolicyData, idx, goal, cfg: PolicyConfig):
    """The non-image inputs of a batch: proprioception, the observation's and the goal's boxes."""
    return _on(cfg, torch.from_numpy(data.proprio[idx]), torch.from_numpy(data.boxes[idx]),
               torch.from_numpy(data.boxes[goal]))


def _on(cfg: PolicyConfig, *tensors):
    """``tensors`` on the training's device (as they are on the CPU; None stays None)."""
    if cfg.device == "cpu":
        return tensors
    return tuple(None if t is None else t.to(cfg.device, non_blocking=True) for t in tensors)


def check_device(device: str) -> None:
    """A ValueError that names the problem unless torch can train on ``device`` here."""
    try:
        dev = torch.device(device)
    except RuntimeError:
        raise ValueError(f"unknown device {device!r}; use cpu or cuda") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} asked for, but torch sees no CUDA GPU on this machine")
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"unknown device {device!r}; use cpu or cuda")


@dataclass
class FeatureBank:
    """A frozen encoder's features of every frame (``encoder="frozen"``), ``views`` of each: view 0
    of the images as they are, the others randomly shifted as the training augmentation shifts them.
    Stored as float16 (a third of a GB for 140 k frames and 4 views), used as float32."""

    obs: np.ndarray  # (views, N, obs dim): the observation images
    goal: np.ndarray  # (views, N, goal dim): the same frames as goals (the goal store's images)
    crop: np.ndarray | None  # (views, N, close-up dim), None without close-ups
    seconds: float = 0.0

    @property
    def views(self) -> int:
        return self.obs.shape[0]

    def features(self, idx: np.ndarray, goal: np.ndarray, rng: np.random.Generator | None) -> torch.Tensor:
        """(n, dims) features of frames ``idx`` with goal frames ``goal``: each part's view drawn at
        random per sample (``rng``), or view 0 (None: no augmentation)."""
        n = len(idx)
        views = rng.integers(0, self.views, (3, n)) if rng is not None else np.zeros((3, n), np.int64)
        parts = [self.obs[views[0], idx], self.goal[views[1], goal]]
        if self.crop is not None:
            parts.append(self.crop[views[2], idx])
        return torch.from_numpy(np.concatenate(parts, 1).astype(np.float32))


def feature_bank(net: PolicyNet, data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None,
                 batch: int = 512) -> FeatureBank:
    """``net``'s image features of every frame of ``data`` in ``cfg.feature_views`` views (seeded by
    ``cfg.seed``); ``progress("features", done, total, nan)`` per batch."""
    torch.set_num_threads(cfg.threads)
    gen = torch.Generator().manual_seed(cfg.seed + 1)
    n, views, convs = len(data.store.images), max(1, cfg.feature_views), cfg.frozen_convs
    goals = (data.goal_store or data.store).images
    d_obs, d_goal, d_crop = net.feature_dims(convs)
    bank = FeatureBank(np.empty((views, n, d_obs), np.float16), np.empty((views, n, d_goal), np.float16),
                       np.empty((views, n, d_crop), np.float16) if net.crop_encoder is not None else None)
    t0, done, total = time.perf_counter(), 0, views * n
    # channels-last copies: inference 1.6 times faster on the CPU (training is not)
    enc, crop_enc = (copy.deepcopy(m).eval().to(cfg.device, memory_format=torch.channels_last)
                     if m is not None else None for m in (net.encoder, net.crop_encoder))

    def features(module, images, pad):
        x = shifted(images, pad, gen).to(cfg.device).contiguous(memory_format=torch.channels_last)
        return (module(x) if convs >= 4 else lower(module, x, convs)).cpu().numpy()

    with torch.inference_mode():
        for v in range(views):
            pad = cfg.shift if v else 0
            for s in range(0, n, batch):
                sl = slice(s, min(n, s + batch))
                bank.obs[v, sl] = features(enc, data.store.images[sl], pad)
                bank.goal[v, sl] = features(enc, goals[sl], pad)
                if bank.crop is not None:
                    bank.crop[v, sl] = features(crop_enc, data.crops[sl], pad)
                done += sl.stop - sl.start
                if progress:
                    progress("features", done, total, float("nan"))
    bank.seconds = time.perf_counter() - t0
    return bank


@dataclass
class TrainedPolicy:
    net: PolicyNet
    cfg: PolicyConfig
    metrics: dict
    losses: list[float]
    #: step -> the weights then, for the checkpoints of ``cfg.selection_steps()`` (the last included)
    snapshots: dict = None
    #: the ensemble's further members (``cfg.ensemble`` > 1), each a TrainedPolicy of its own seed
    members: list = field(default_factory=list)


def _shared(key: str, convs: int) -> bool:
    """Whether the weight ``key`` of a PolicyNet is part of the pretrained encoder that a member
    takes (``convs`` 4: all of both image encoders; fewer: their first ``convs`` convolutions)."""
    parts = key.split(".")
    if parts[0] not in ("encoder", "crop_encoder"):
        return False
    return convs >= 4 or (parts[1] == "conv" and int(parts[2]) < 2 * convs)


def train_policy(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None,
                 bank: FeatureBank | None = None, encoder: dict | None = None) -> TrainedPolicy:
    """The policy trained on ``data``; its config (in the checkpoint) records the action bounds used.

    With ``bank`` (the features of a frozen encoder whose weights ``encoder`` holds) only the trunk
    and the head train, on the bank's features; the network keeps the encoder's weights, so that the
    checkpoint is a whole policy."""
    if data.action_high is not None and not cfg.action_high:
        cfg = replace(cfg, action_high=[float(v) for v in data.action_high])
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    store = data.store
    train_eps, val_eps = split_episodes(len(store.episodes), cfg.val_fraction, cfg.seed)
    train_idx = training_frames(data, train_eps, cfg)
    net = PolicyNet(cfg, data.boxes.shape[1])
    params = list(net.parameters())
    # with a bank: how much of the encoders it stands for (the rest is this network's own to train)
    convs = cfg.frozen_convs if bank is not None else 4
    if encoder is not None:  # a pretrained encoder: frozen (with its ``bank``) or fine-tuned
        wanted = [k for k in net.state_dict() if _shared(k, convs)]
        if any(k not in encoder for k in wanted):
            raise ValueError("the pretrained encoder's weights do not fit this policy's encoders")
        net.load_state_dict({k: encoder[k] for k in wanted}, strict=False)
    net.to(cfg.device)
    if bank is not None:
        for module in (net.encoder, net.crop_encoder):
            if module is not None:
                (module if convs >= 4 else module.conv[:2 * convs]).requires_grad_(False)
        params = [p for p in net.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=1e-4)
    sched = one_cycle(opt, cfg.lr, cfg.steps, 0.05)

    keep = set(cfg.selection_steps()) if cfg.rolls_out() else set()
    snapshots = {}

    def batch_loss(step):
        if step in keep:  # the weights after ``step`` steps, before this one changes them
            snapshots[step] = {k: v.detach().to("cpu", copy=True) for k, v in net.state_dict().items()}
        idx = rng.choice(train_idx, cfg.batch)
        goal, target = sample_targets(data, idx, cfg, rng)
        c = (net.condition_from(net.finish(*_on(cfg, bank.features(idx, goal, rng)), convs),
                                *_vectors(data, idx, goal, cfg))
             if bank is not None
             else net.condition(*batch_inputs(data, idx, goal, cfg, gen, True)))
        return net.loss(c, *_on(cfg, torch.from_numpy(target)), gen)

    t0 = time.perf_counter()
    losses = fit(net, opt, sched, cfg.steps, batch_loss, "policy", progress)
    if keep:
        snapshots[cfg.steps] = {k: v.detach().to("cpu", copy=True) for k, v in net.state_dict().items()}
    metrics = {"train_s": time.perf_counter() - t0}
    if len(val_eps):  # held-out action error of the first executed actions
        val_idx = np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in val_eps])
        idx = rng.choice(val_idx, min(1024, len(val_idx)), replace=False)
        goal, target = sample_targets(data, idx, cfg, rng)
        with torch.no_grad():
            c = (net.condition_from(net.finish(*_on(cfg, bank.features(idx, goal, None)), convs),
                                    *_vectors(data, idx, goal, cfg))
                 if bank is not None
                 else net.condition(*batch_inputs(data, idx, goal, cfg, gen, False)))
            pred = net.sample(c, gen).cpu().numpy()
        k = cfg.execute * 7
        err = np.abs(pred[:, :k] - target[:, :k]).reshape(-1, cfg.execute, 7).mean((0, 1))
        metrics.update(val_mae_per_dim=[float(v) for v in err], val_mae=float(err.mean()),
                       val_episodes=[store.episodes[e] for e in val_eps])
    return TrainedPolicy(net.cpu(), cfg, metrics, losses, snapshots or None)


def _in_turn(seeds: list[int], per: int, progress: Callable | None, train: Callable) -> list[TrainedPolicy]:
    """``train(seed, progress)`` for each seed in turn, ``progress`` counting the ``per`` steps of
    each after those of the ones before."""
    out, done = [], [0]

    def counted(name, step, n, loss):
        if progress and name == "features":  # not steps: passed on as it is
            progress(name, step, n, loss)
        elif progress:
            progress(name, done[0] + step, per * len(seeds), loss)

    for s in seeds:
        out.append(train(s, counted))
        done[0] += per
    return out


#: what forked member trainings inherit (the play data is not copied): set just before the fork
_FORKED: dict = {}


def _member(job):
    """One member's training in a forked worker, its progress sent to the parent."""
    i, cfg = job
    q = _FORKED["queue"]
    tp = train_policy(_FORKED["data"], replace(cfg, threads=1), lambda name, step, n, loss: q.put((i, step, loss)),
                      _FORKED.get("bank"), _FORKED.get("encoder"))
    return tp.net.state_dict(), tp.cfg, tp.metrics, tp.losses, tp.snapshots


def _side_by_side(data: PolicyData, cfgs: list[PolicyConfig], workers: int,
                  progress: Callable | None, bank: FeatureBank | None = None, encoder: dict | None = None,
                  before: int = 0, total: int | None = None) -> list[TrainedPolicy]:
    """:func:`train_policy` of each config, ``workers`` at a time in forked processes of one thread
    each; ``progress`` counts the steps of all of them together (after ``before`` of ``total``)."""
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    _FORKED.update(data=data, queue=q, bank=bank, encoder=encoder)
    done, loss = [0] * len(cfgs), float("nan")
    total = total or sum(c.steps for c in cfgs)
    try:
        with ctx.Pool(workers) as pool:
            result = pool.map_async(_member, list(enumerate(cfgs)), chunksize=1)
            while not result.ready():
                try:
                    i, step, loss = q.get(timeout=0.5)
                except queue.Empty:
                    continue
                done[i] = step
                if progress:
                    progress("policy", before + sum(done), total, loss)
            out = result.get()
    finally:
        _FORKED.clear()
    trained = []
    for cfg, (state, mcfg, metrics, losses, snapshots) in zip(cfgs, out):
        net = PolicyNet(mcfg, data.boxes.shape[1])
        net.load_state_dict(state)
        net.eval()
        trained.append(TrainedPolicy(net, replace(mcfg, threads=cfg.threads), metrics, losses, snapshots))
    if progress:
        progress("policy", before + sum(c.steps for c in cfgs), total, loss)
    return trained


def encoder_config(cfg: PolicyConfig) -> PolicyConfig:
    """The settings the frozen encoder of ``cfg`` is trained with (one end-to-end network); what
    only the members or the feature bank use is set to a fixed value, so that recipes differing in
    those alone share one encoder."""
    seed = cfg.seed if cfg.encoder_seed < 0 else cfg.encoder_seed
    # fixed values, not the defaults: a new default must not rename every encoder in the caches;
    # the encoder learns from each episode's own goals, other episodes' keyframes are the heads'
    return replace(cfg, steps=cfg.encoder_steps, seed=seed, encoder="end-to-end", ensemble=1, select=0,
                   select_seeds=1, member_workers=0, feature_views=1, frozen_convs=4, cross_episode_goals=0.0)


def data_digest(data: PolicyData) -> str:
    """A digest of every array the policy trains on (a few seconds for a benchmark run's)."""
    h = hashlib.sha1()
    goals = data.goal_store.images if data.goal_store is not None else None
    for a in (data.store.offsets, data.store.images, goals, data.actions, data.proprio, data.boxes,
              data.next_keyframe, data.crops, data.action_high):
        h.update(b"-" if a is None else np.ascontiguousarray(a).data)
    return h.hexdigest()


def _key(*parts) -> str:
    return hashlib.sha1(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:16]


def _save(path: Path, arrays: dict) -> None:
    """``arrays`` in ``path`` (an .npz), whole or not at all."""
    write_whole(path, lambda f: np.savez(f, **arrays))


def frozen_encoder(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None, total: int | None = None,
                   cache: Path | None = None, features: bool = True) -> tuple[dict, FeatureBank | None, dict]:
    """(the pretrained encoder's weights, its feature bank, what to record of it) for ``cfg``:
    trained and computed, or read from ``cache`` (a folder) where an earlier training of the same
    data, code and settings left them: the weights in ``policy-encoder-<digest>.npz``, the bank
    (its views and where it ends, :attr:`PolicyConfig.frozen_convs`) in ``policy-features-<digest>.npz``.
    ``features=False``: no bank (the fine-tuned recipe needs the weights only). ``progress`` counts
    the encoder's steps (of ``total``)."""
    ecfg = encoder_config(cfg)
    wkey = _key(data_digest(data), asdict(ecfg), torch.__version__, _SOURCE)
    wpath = Path(cache) / f"policy-encoder-{wkey}.npz" if cache is not None else None
    bpath = (Path(cache) / f"policy-features-{_key(wkey, cfg.feature_views, cfg.frozen_convs)}.npz"
             if cache is not None else None)
    cached = wpath is not None and wpath.exists()
    if cached:
        with np.load(wpath) as z:
            info = json.loads(str(z["info"]))
            state = {k: torch.from_numpy(z["w/" + k]) for k in info["keys"]}
        record = info["record"]
        if progress:
            progress("policy", cfg.encoder_steps, total or cfg.encoder_steps, float("nan"))
    else:
        enc = train_policy(data, ecfg, lambda name, step, n, loss: progress and progress("policy", step, total or n, loss))
        state = enc.net.state_dict()
        record = {"steps": cfg.encoder_steps, "seed": ecfg.seed, "train_s": enc.metrics["train_s"],
                  "val_mae": enc.metrics.get("val_mae")}
        if wpath is not None:
            _save(wpath, {**{"w/" + k: v.numpy() for k, v in state.items()},
                          "info": np.array(json.dumps({"keys": list(state), "record": record}))})
    record = {**record, "cached": cached}
    if not features:
        return state, None, record
    if bpath is not None and bpath.exists():
        with np.load(bpath) as z:
            bank = FeatureBank(z["obs"], z["goal"], z["crop"] if "crop" in z.files else None, float(z["seconds"]))
        cached_bank = True
    else:
        net = PolicyNet(ecfg, data.boxes.shape[1])
        net.load_state_dict(state)
        bank = feature_bank(net, data, replace(cfg, seed=ecfg.seed), progress)
        cached_bank = False
        if bpath is not None:
            _save(bpath, {"obs": bank.obs, "goal": bank.goal, "seconds": np.array(bank.seconds),
                          **({"crop": bank.crop} if bank.crop is not None else {})})
    return state, bank, {**record, "features_s": bank.seconds, "feature_views": bank.views,
                         "frozen_convs": cfg.frozen_convs, "features_cached": cached_bank}


def train_ensemble(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None,
                   cache: Path | None = None) -> TrainedPolicy:
    """The policy of ``cfg``: one :func:`train_policy` per seed of ``cfg.member_seeds()``, the
    first holding the others as :attr:`TrainedPolicy.members` (its config the recipe's, with its own
    seed), side by side (:attr:`PolicyConfig.member_workers`) or in turn. ``progress(name, step,
    steps, loss)`` counts the steps of all members together. Metrics: the wall-clock time of
    training them all, each member's seed, own time and held-out error (on its own
    held-out episodes: the members split the play data by their seeds) and their mean.

    ``encoder="frozen"``: the members train on one frozen encoder's features (:func:`frozen_encoder`,
    kept in and read from the folder ``cache`` where given)."""
    if cfg.encoder not in POLICY_ENCODERS:
        raise ValueError(f"unknown policy encoder {cfg.encoder!r}; use {' or '.join(POLICY_ENCODERS)}")
    if cfg.action_space not in ACTION_SPACES:
        raise ValueError(f"unknown action space {cfg.action_space!r}; use {' or '.join(ACTION_SPACES)}")
    if cfg.encoder == "frozen" and cfg.frozen_convs not in (1, 2, 3, 4):
        raise ValueError(f"frozen_convs counts the encoder's shared convolutions, 1 to 4, not {cfg.frozen_convs}")
    if cfg.encoder == "frozen" and cfg.frozen_convs < 4 and cfg.keypoints:
        raise ValueError("keypoints need the whole encoder frozen (frozen_convs 4) or none of it")
    check_device(cfg.device)
    seeds = cfg.member_seeds()
    workers = len(seeds) if cfg.member_workers == 0 else min(cfg.member_workers, len(seeds))
    if cfg.device != "cpu":  # one GPU: the members in turn on it (a forked process cannot use CUDA)
        workers = 1
    t0 = time.perf_counter()
    bank, encoder, before, extra = None, None, 0, {}
    total = cfg.training_steps() // max(1, cfg.select_seeds)
    if cfg.encoder in ("frozen", "finetune"):
        # finetune: the members start from it and train it on with their heads (no features)
        encoder, bank, extra["encoder"] = frozen_encoder(data, cfg, progress, total, cache,
                                                         features=cfg.encoder == "frozen")
        before = cfg.encoder_steps
    if workers > 1:
        trained = _side_by_side(data, [replace(cfg, seed=s) for s in seeds], workers, progress, bank, encoder,
                                before, total)
    else:
        def counted(name, step, n, loss):
            if progress:
                progress(name, before + step, total, loss)

        trained = _in_turn(seeds, cfg.steps, counted,
                           lambda s, p: train_policy(data, replace(cfg, seed=s), p, bank, encoder))
    first = trained[0]
    if len(trained) == 1 and not extra:
        return first
    members = [{"seed": m.cfg.seed, "train_s": m.metrics["train_s"], "val_mae": m.metrics.get("val_mae")}
               for m in trained]
    maes = [m["val_mae"] for m in members if m["val_mae"] is not None]
    # the recipe's time is the wall clock's: side by side, less than the sum of the members' own
    metrics = {**first.metrics, **extra, "train_s": time.perf_counter() - t0, "members": members}
    if maes:
        metrics["val_mae"] = float(np.mean(maes))
    return TrainedPolicy(first.net, first.cfg, metrics, first.losses, first.snapshots, trained[1:])


def train_candidates(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None,
                     cache: Path | None = None) -> list[TrainedPolicy]:
    """The ``cfg.select_seeds`` candidates of the recipe (:func:`train_ensemble` each, from the
    seeds of ``cfg.candidate_seeds()``), which selection by validation rollouts then compares;
    ``progress`` counts the steps of all of them."""
    return _in_turn(cfg.candidate_seeds(), cfg.training_steps() // max(1, cfg.select_seeds), progress,
                    lambda s, p: train_ensemble(data, replace(cfg, seed=s), p, cache))


def policy_bytes(tp: TrainedPolicy, step: int | None = None) -> bytes:
    """The checkpoint of ``tp`` (``step``: of its snapshot after that many steps, every member's):
    the first member's weights as ``state_dict``, the others' as ``members``."""
    def weights(t: TrainedPolicy):
        return t.net.state_dict() if step is None else t.snapshots[step]

    buf = io.BytesIO()
    torch.save({"kind": "policy", "config": asdict(tp.cfg), "state_dict": weights(tp),
                "members": [weights(m) for m in tp.members],
                "box_dim": 2 * tp.net.box_dim,
                "metrics": tp.metrics,
                "losses": tp.losses}, buf)
    return buf.getvalue()
