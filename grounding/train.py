"""Training of the next-state predictor and the reachability network, with held-out metrics."""

from __future__ import annotations

import io
import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.metrics import roc_auc_score

from grounding.config import TrainConfig  # noqa: F401  (re-exported: its home before)
from grounding.data import FrameStore, node_targets, split_episodes
from grounding.nets import Predictor, Reachability, fit, nce_binary_loss, one_cycle, shifted, to_tensor
from symbolize.graph import SymbolicGraph

Progress = Callable[[str, int, int, float], None]  # (what, step, total, loss)


@dataclass
class Trained:
    model: torch.nn.Module
    metrics: dict
    losses: list[float] = field(default_factory=list)


def _setup(cfg: TrainConfig) -> tuple[np.random.Generator, torch.Generator]:
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    return np.random.default_rng(cfg.seed), torch.Generator().manual_seed(cfg.seed)


def _frames_of(store: FrameStore, episodes: np.ndarray) -> np.ndarray:
    return np.concatenate([np.arange(store.offsets[e], store.offsets[e + 1]) for e in episodes])


def _batched(fn, x: np.ndarray, batch: int = 1024) -> np.ndarray:
    out = []
    with torch.no_grad():
        for s in range(0, len(x), batch):
            out.append(fn(to_tensor(x[s:s + batch])).numpy())
    return np.concatenate(out) if out else np.zeros((0,))


# ------------------------------------------------------------------------------ predictor
def train_predictor(store: FrameStore, graph: SymbolicGraph, cfg: TrainConfig,
                    progress: Progress | None = None) -> Trained:
    """C(O_t) by cross-entropy on :func:`grounding.data.node_targets`; held-out top-1/top-3."""
    rng, gen = _setup(cfg)
    targets = node_targets(store, graph, cfg.rest_window)
    train_eps, val_eps = split_episodes(len(store.episodes), cfg.val_fraction, cfg.seed)
    train_idx = _frames_of(store, train_eps)
    train_idx = train_idx[targets[train_idx] >= 0]
    model = Predictor(len(graph.nodes), cfg.image_size, cfg.width, 128)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    # a short warm-up keeps the first large steps from killing units in small runs
    sched = one_cycle(opt, cfg.lr, cfg.predictor_steps, 0.1)

    def batch_loss(step):
        b = rng.choice(train_idx, cfg.batch)
        x = shifted(store.images[b], cfg.shift, gen)
        return F.cross_entropy(model(x), torch.from_numpy(targets[b]))

    t0 = time.perf_counter()
    losses = fit(model, opt, sched, cfg.predictor_steps, batch_loss, "predictor", progress)
    metrics = {"train_s": time.perf_counter() - t0, "train_frames": int(len(train_idx))}
    if len(val_eps):
        val_idx = _frames_of(store, val_eps)
        val_idx = val_idx[targets[val_idx] >= 0]
        logits = _batched(model, store.images[val_idx])
        y = targets[val_idx]
        top3 = np.argsort(-logits, 1)[:, :3]
        metrics.update(val_frames=int(len(val_idx)), val_episodes=[store.episodes[e] for e in val_eps],
                       top1=float((top3[:, 0] == y).mean()), top3=float((top3 == y[:, None]).any(1).mean()))
    return Trained(model, metrics, losses)


# ------------------------------------------------------------------------------ reachability
def _future(rng: np.random.Generator, store: FrameStore, idx: np.ndarray, gamma: float) -> np.ndarray:
    ep = np.searchsorted(store.offsets, idx, side="right") - 1
    end = store.offsets[ep + 1] - 1
    k = rng.geometric(1.0 - gamma, size=len(idx))
    return np.minimum(idx + k, end)


def train_reachability(store: FrameStore, cfg: TrainConfig, progress: Progress | None = None) -> Trained:
    """R(s, g) = phi(s)^T psi(g) with the NCE-binary loss of contrastive RL; the threshold delta
    is the least R over positive pairs; held-out ROC AUC of future frames against random ones."""
    rng, gen = _setup(cfg)
    train_eps, val_eps = split_episodes(len(store.episodes), cfg.val_fraction, cfg.seed)
    train_idx = _frames_of(store, train_eps)
    model = Reachability(cfg.image_size, cfg.width, cfg.embed_dim)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    sched = one_cycle(opt, cfg.lr, cfg.reach_steps, 0.1)

    def batch_loss(step):
        s = rng.choice(train_idx, cfg.batch)
        g = _future(rng, store, s, cfg.gamma)
        xs = shifted(store.images[s], cfg.shift, gen)
        xg = shifted(store.images[g], cfg.shift, gen)
        return nce_binary_loss(model(xs, xg))

    t0 = time.perf_counter()
    losses = fit(model, opt, sched, cfg.reach_steps, batch_loss, "reachability", progress, cfg.reach_grad_clip)
    metrics = {"train_s": time.perf_counter() - t0, "train_frames": int(len(train_idx))}
    # delta: the least R over positive pairs (a fixed sample of training positives)
    s = rng.choice(train_idx, 4096)
    g = _future(rng, store, s, cfg.gamma)
    r_pos = (_batched(model.phi, store.images[s]) * _batched(model.psi, store.images[g])).sum(1)
    metrics.update(delta=float(r_pos.min()), delta_quantile=float(np.quantile(r_pos, cfg.delta_quantile)),
                   delta_q=cfg.delta_quantile, positives_median=float(np.median(r_pos)))
    if len(val_eps):
        val_idx = _frames_of(store, val_eps)
        s = rng.choice(val_idx, 2048)
        pos = _future(rng, store, s, cfg.gamma)
        neg = rng.choice(int(store.offsets[-1]), 2048)
        ps = _batched(model.phi, store.images[s])
        r_p = (ps * _batched(model.psi, store.images[pos])).sum(1)
        r_n = (ps * _batched(model.psi, store.images[neg])).sum(1)
        auc = roc_auc_score(np.r_[np.ones(len(r_p)), np.zeros(len(r_n))], np.r_[r_p, r_n])
        metrics.update(val_auc=float(auc), val_episodes=[store.episodes[e] for e in val_eps])
    return Trained(model, metrics, losses)


# ------------------------------------------------------------------------------ persistence
def save_bytes(kind: str, trained: Trained, cfg: TrainConfig, extra: dict | None = None) -> bytes:
    buf = io.BytesIO()
    torch.save({"kind": kind, "config": asdict(cfg), "state_dict": trained.model.state_dict(),
                "metrics": trained.metrics, "losses": trained.losses, **(extra or {})}, buf)
    return buf.getvalue()


def loss_curves_png(curves: dict[str, list[float]]) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(5.5 * len(curves), 3.6), squeeze=False)
    for ax, (name, losses) in zip(axes[0], curves.items()):
        v = np.asarray(losses)
        ax.plot(v, lw=0.5, alpha=0.4, color="tab:blue")
        if len(v) > 50:
            k = max(1, len(v) // 50)
            ax.plot(np.arange(len(v) - k + 1) + k // 2, np.convolve(v, np.ones(k) / k, mode="valid"), color="tab:blue")
        ax.set_title(f"{name} training loss", fontsize=10)
        ax.set_xlabel("step")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()
