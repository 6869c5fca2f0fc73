"""Small torch networks: a conv encoder, the next-state predictor C and the reachability R."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


def to_tensor(images: np.ndarray) -> torch.Tensor:
    """uint8 (N, H, W, 3) -> float (N, 3, H, W) in [-0.5, 0.5]."""
    arr = np.ascontiguousarray(images)
    if not arr.flags.writeable:  # a memory-mapped cache: torch wants writable memory
        arr = arr.copy()
    x = torch.from_numpy(arr).permute(0, 3, 1, 2).float()
    return x.div_(255.0).sub_(0.5)


def random_shift(x: torch.Tensor, pad: int, generator: torch.Generator) -> torch.Tensor:
    """DrQ-style augmentation: pad by replication and crop back at a random offset per image."""
    if pad <= 0:
        return x
    n, c, h, w = x.shape
    padded = F.pad(x, (pad, pad, pad, pad), mode="replicate")
    dx = torch.randint(0, 2 * pad + 1, (n,), generator=generator)
    dy = torch.randint(0, 2 * pad + 1, (n,), generator=generator)
    rows = (torch.arange(h)[None, :] + dy[:, None])  # (n, h)
    cols = (torch.arange(w)[None, :] + dx[:, None])  # (n, w)
    idx_n = torch.arange(n)[:, None, None]
    return padded.permute(0, 2, 3, 1)[idx_n, rows[:, :, None], cols[:, None, :]].permute(0, 3, 1, 2)


def shifted(images: np.ndarray, pad: int, generator: torch.Generator) -> torch.Tensor:
    """``random_shift(to_tensor(images), pad, generator)``, value for value (the same offsets from
    ``generator``), cropped from the uint8 images before they are converted: a quarter of the bytes
    and a slice per image instead of a gather (a policy training step at batch 128: 88 -> 81 ms)."""
    if pad <= 0:
        return to_tensor(images)
    n, h, w = images.shape[:3]
    dx = torch.randint(0, 2 * pad + 1, (n,), generator=generator).numpy()
    dy = torch.randint(0, 2 * pad + 1, (n,), generator=generator).numpy()
    padded = np.pad(images, ((0, 0), (pad, pad), (pad, pad), (0, 0)), mode="edge")
    out = np.empty((n, h, w, images.shape[3]), dtype=images.dtype)
    for i in range(n):
        out[i] = padded[i, dy[i]:dy[i] + h, dx[i]:dx[i] + w]
    return to_tensor(out)


class SpatialSoftmax(nn.Module):
    """(n, channels, H, W) feature maps -> the expected image coordinates of ``k`` learned
    keypoints (x, y in [-1, 1]): where something is, to a fraction of a pixel, which flattening a
    coarse map blurs (as in robomimic's visuomotor policies)."""

    def __init__(self, channels: int, k: int, height: int, width: int):
        super().__init__()
        self.proj = nn.Conv2d(channels, k, 1)
        self.log_temp = nn.Parameter(torch.zeros(()))
        ys, xs = torch.meshgrid(torch.linspace(-1, 1, height), torch.linspace(-1, 1, width), indexing="ij")
        # made once: the map size is fixed by the encoder's input size
        self.register_buffer("grid", torch.stack([xs.reshape(-1), ys.reshape(-1)], 1), persistent=False)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        att = torch.softmax(self.proj(h).flatten(2) / self.log_temp.exp(), -1)  # (n, k, H*W)
        return (att @ self.grid).flatten(1)  # (n, 2k)


class ConvEncoder(nn.Module):
    """Four strided convolutions and a linear layer: (N, 3, S, S) -> (N, dim).

    ``keypoints`` > 0 adds a spatial softmax over the second convolution's map (a quarter of the
    input's resolution) whose keypoint coordinates join the flattened features."""

    def __init__(self, size: int = 48, width: int = 16, dim: int = 128, keypoints: int = 0):
        super().__init__()
        c = width
        self.conv = nn.Sequential(
            nn.Conv2d(3, c, 5, 2, 2), nn.ReLU(),
            nn.Conv2d(c, 2 * c, 3, 2, 1), nn.ReLU(),
            nn.Conv2d(2 * c, 2 * c, 3, 2, 1), nn.ReLU(),
            nn.Conv2d(2 * c, 4 * c, 3, 2, 1), nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            n = self.conv(torch.zeros(1, 3, size, size)).shape[1]
            mid = self.conv[:4](torch.zeros(1, 3, size, size)).shape[2:]
        self.keypoints = SpatialSoftmax(2 * c, keypoints, *mid) if keypoints else None
        self.fc = nn.Sequential(nn.Linear(n + 2 * keypoints, dim), nn.LayerNorm(dim), nn.ReLU())
        self.dim = dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.keypoints is None:
            return self.fc(self.conv(x))
        for i, layer in enumerate(self.conv):
            x = layer(x)
            if i == 3:  # the map after the second convolution
                kp = self.keypoints(x)
        return self.fc(torch.cat([x, kp], 1))


class Predictor(nn.Module):
    """C(O_t): logits over the graph's nodes for the next symbolic state."""

    def __init__(self, n_nodes: int, size: int = 48, width: int = 16, dim: int = 128):
        super().__init__()
        self.encoder = ConvEncoder(size, width, dim)
        self.head = nn.Linear(dim, n_nodes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(x))


class Reachability(nn.Module):
    """R(s, g) = phi(s)^T psi(g), with separate encoders for the state and the goal."""

    def __init__(self, size: int = 48, width: int = 16, dim: int = 64):
        super().__init__()
        self.phi_net = nn.Sequential(ConvEncoder(size, width, 128), nn.Linear(128, dim))
        self.psi_net = nn.Sequential(ConvEncoder(size, width, 128), nn.Linear(128, dim))

    def phi(self, x: torch.Tensor) -> torch.Tensor:
        return self.phi_net(x)

    def psi(self, x: torch.Tensor) -> torch.Tensor:
        return self.psi_net(x)

    def forward(self, s: torch.Tensor, g: torch.Tensor) -> torch.Tensor:
        """All pairs: (N, M) logits phi(s_i)^T psi(g_j)."""
        return self.phi(s) @ self.psi(g).T


def nce_binary_loss(logits: torch.Tensor) -> torch.Tensor:
    """Contrastive RL's NCE-binary: the diagonal (each state's own future) is positive, every
    other batch element's future is a negative; binary cross-entropy on all pairs."""
    n = logits.shape[0]
    labels = torch.eye(n, device=logits.device)
    pos = F.binary_cross_entropy_with_logits(logits.diagonal(), torch.ones(n), reduction="sum")
    neg = F.binary_cross_entropy_with_logits(logits, labels, reduction="none")
    neg = (neg * (1 - labels)).sum()
    return (pos + neg / max(n - 1, 1)) / n


def one_cycle(opt, lr: float, steps: int, warmup: float):
    """The one-cycle learning-rate schedule over ``steps`` with ``warmup`` of them rising; at least
    two warm-up steps (torch's schedule divides by zero on a shorter warm-up: ``--steps 20``)."""
    return torch.optim.lr_scheduler.OneCycleLR(opt, lr, total_steps=steps, pct_start=min(0.5, max(warmup, 2.5 / steps)))


def fit(model: nn.Module, opt, sched, steps: int, batch_loss, name: str, progress=None,
        grad_clip: float = 0.0) -> list[float]:
    """The training loop of every learned module: ``batch_loss(step)`` gives the loss of one
    minibatch; the optimizer and the schedule step after it.  ``progress(name, step, steps, loss)``
    hears every 25 steps (the mean of the last 25 losses).  Leaves the model in eval mode."""
    losses: list[float] = []
    model.train()
    for step in range(steps):
        loss = batch_loss(step)
        opt.zero_grad()
        loss.backward()
        if grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
        opt.step()
        sched.step()
        losses.append(loss.item())
        if progress and (step % 25 == 0 or step == steps - 1):
            progress(name, step + 1, steps, float(np.mean(losses[-25:])))
    model.eval()
    return losses
