"""Training the policy on play data with hindsight goals, held-out action error, checkpoints."""

from __future__ import annotations

import io
import multiprocessing as mp
import queue
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Callable

import numpy as np
import torch

from grounding.data import split_episodes
from grounding.nets import fit, one_cycle, shifted
from grounding.policy.configuration import PolicyConfig
from grounding.policy.data import PolicyData
from grounding.policy.modeling import PolicyNet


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
    pad = cfg.shift if augment else 0
    obs = shifted(data.store.images[idx], pad, gen)
    g = shifted((data.goal_store or data.store).images[goal], pad, gen)
    crop = shifted(data.crops[idx], pad, gen) if data.crops is not None else None
    return (obs, g, torch.from_numpy(data.proprio[idx]), torch.from_numpy(data.boxes[idx]),
            torch.from_numpy(data.boxes[goal]), crop)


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


def train_policy(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None) -> TrainedPolicy:
    """The policy trained on ``data``; its config (in the checkpoint) records the action bounds used."""
    if data.action_high is not None and not cfg.action_high:
        cfg = replace(cfg, action_high=[float(v) for v in data.action_high])
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    store = data.store
    train_eps, val_eps = split_episodes(len(store.episodes), cfg.val_fraction, cfg.seed)
    train_idx = np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in train_eps])
    net = PolicyNet(cfg, data.boxes.shape[1])
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=1e-4)
    sched = one_cycle(opt, cfg.lr, cfg.steps, 0.05)

    keep = set(cfg.selection_steps()) if cfg.rolls_out() else set()
    snapshots = {}

    def batch_loss(step):
        if step in keep:  # the weights after ``step`` steps, before this one changes them
            snapshots[step] = {k: v.detach().clone() for k, v in net.state_dict().items()}
        idx = rng.choice(train_idx, cfg.batch)
        goal, target = _sample(data, idx, cfg, rng)
        c = net.condition(*_batch_tensors(data, idx, goal, cfg, gen, True))
        return net.loss(c, torch.from_numpy(target), gen)

    t0 = time.perf_counter()
    losses = fit(net, opt, sched, cfg.steps, batch_loss, "policy", progress)
    if keep:
        snapshots[cfg.steps] = {k: v.detach().clone() for k, v in net.state_dict().items()}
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
    return TrainedPolicy(net, cfg, metrics, losses, snapshots or None)


def _in_turn(seeds: list[int], per: int, progress: Callable | None, train: Callable) -> list[TrainedPolicy]:
    """``train(seed, progress)`` for each seed in turn, ``progress`` counting the ``per`` steps of
    each after those of the ones before."""
    out, done = [], [0]

    def counted(name, step, n, loss):
        if progress:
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
    tp = train_policy(_FORKED["data"], replace(cfg, threads=1), lambda name, step, n, loss: q.put((i, step, loss)))
    return tp.net.state_dict(), tp.cfg, tp.metrics, tp.losses, tp.snapshots


def _side_by_side(data: PolicyData, cfgs: list[PolicyConfig], workers: int,
                  progress: Callable | None) -> list[TrainedPolicy]:
    """:func:`train_policy` of each config, ``workers`` at a time in forked processes of one thread
    each; ``progress`` counts the steps of all of them together."""
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    _FORKED.update(data=data, queue=q)
    done, loss = [0] * len(cfgs), float("nan")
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
                    progress("policy", sum(done), sum(c.steps for c in cfgs), loss)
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
        progress("policy", sum(c.steps for c in cfgs), sum(c.steps for c in cfgs), loss)
    return trained


def train_ensemble(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None) -> TrainedPolicy:
    """The policy of ``cfg``: one :func:`train_policy` per seed of ``cfg.member_seeds()``, the
    first holding the others as :attr:`TrainedPolicy.members` (its config the recipe's, with its own
    seed), side by side (:attr:`PolicyConfig.member_workers`) or in turn. ``progress(name, step,
    steps, loss)`` counts the steps of all members together. Metrics: the wall-clock time of
    training them all, each member's seed, own time and held-out error (on its own
    held-out episodes: the members split the play data by their seeds) and their mean."""
    seeds = cfg.member_seeds()
    workers = len(seeds) if cfg.member_workers == 0 else min(cfg.member_workers, len(seeds))
    t0 = time.perf_counter()
    if workers > 1:
        trained = _side_by_side(data, [replace(cfg, seed=s) for s in seeds], workers, progress)
    else:
        trained = _in_turn(seeds, cfg.steps, progress, lambda s, p: train_policy(data, replace(cfg, seed=s), p))
    first = trained[0]
    if len(trained) == 1:
        return first
    members = [{"seed": m.cfg.seed, "train_s": m.metrics["train_s"], "val_mae": m.metrics.get("val_mae")}
               for m in trained]
    maes = [m["val_mae"] for m in members if m["val_mae"] is not None]
    # the recipe's time is the wall clock's: side by side, less than the sum of the members' own
    metrics = {**first.metrics, "train_s": time.perf_counter() - t0, "members": members}
    if maes:
        metrics["val_mae"] = float(np.mean(maes))
    return TrainedPolicy(first.net, first.cfg, metrics, first.losses, first.snapshots, trained[1:])


def train_candidates(data: PolicyData, cfg: PolicyConfig, progress: Callable | None = None) -> list[TrainedPolicy]:
    """The ``cfg.select_seeds`` candidates of the recipe (:func:`train_ensemble` each, from the
    seeds of ``cfg.candidate_seeds()``), which selection by validation rollouts then compares;
    ``progress`` counts the steps of all of them."""
    return _in_turn(cfg.candidate_seeds(), cfg.steps * max(1, cfg.ensemble), progress,
                    lambda s, p: train_ensemble(data, replace(cfg, seed=s), p))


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
