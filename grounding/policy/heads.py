"""The policy's action heads, picked by name (``PolicyConfig.head``) from
:data:`grounding.policy.configuration.POLICY_HEADS`.

A head maps the trunk's condition ``c`` (batch, cond_dim) to an action chunk (batch, act_dim):
``loss(c, target, gen)`` for training and ``sample(c, gen)`` for inference.  Heads are
``nn.Sequential`` so their parameters keep the names checkpoints store (``head.0.weight``...).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from grounding.config import GRIPPER_LOSSES


class RegressionHead(nn.Sequential):
    """Predicts the chunk directly (mean squared error); with ``cfg.gripper_loss`` "bce" each step's
    gripper command is a logit instead, trained as open or shut (binary cross-entropy) and given as
    ``2 * sigmoid - 1``: its sign the class, its size the confidence."""

    def __init__(self, cond_dim: int, act_dim: int, cfg):
        super().__init__(nn.Linear(cond_dim, 512), nn.ReLU(), nn.Linear(512, act_dim))
        if cfg.gripper_loss not in GRIPPER_LOSSES:
            raise ValueError(f"unknown gripper loss {cfg.gripper_loss!r}; use {' or '.join(GRIPPER_LOSSES)}")
        # every step's 7th value is its gripper command
        self._grip = torch.arange(act_dim) % 7 == 6 if cfg.gripper_loss == "bce" else None

    def loss(self, c: torch.Tensor, target: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        pred = self(c)
        if self._grip is None:
            return F.mse_loss(pred, target)
        g = self._grip.to(pred.device)
        squared = F.mse_loss(pred[:, ~g], target[:, ~g], reduction="sum")
        crossed = F.binary_cross_entropy_with_logits(pred[:, g], (target[:, g] > 0).float(), reduction="sum")
        return (squared + crossed) / pred.numel()

    def sample(self, c: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        out = self(c)
        if self._grip is not None:
            g = self._grip.to(out.device)
            out = torch.where(g, torch.tanh(out / 2), out)  # tanh(x / 2) = 2 sigmoid(x) - 1
        return out


class FlowHead(nn.Sequential):
    """Flow matching (as the paper's AdaFlow): a velocity field that carries noise to the chunk,
    integrated in ``cfg.flow_steps`` Euler steps."""

    def __init__(self, cond_dim: int, act_dim: int, cfg):
        super().__init__(nn.Linear(cond_dim + act_dim + 16, 512), nn.ReLU(), nn.Linear(512, 512), nn.ReLU(),
                         nn.Linear(512, act_dim))
        if cfg.gripper_loss != "mse":
            raise ValueError("the flow head learns the gripper command as the rest (gripper_loss 'mse')")
        self.act_dim = act_dim
        self.steps = cfg.flow_steps

    @staticmethod
    def _time_embedding(tau: torch.Tensor) -> torch.Tensor:
        freqs = torch.arange(8, dtype=torch.float32, device=tau.device) + 1.0
        ang = tau[:, None] * freqs[None] * np.pi
        return torch.cat([torch.sin(ang), torch.cos(ang)], 1)

    def velocity(self, c: torch.Tensor, x: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        return self(torch.cat([c, x, self._time_embedding(tau)], 1))

    def loss(self, c: torch.Tensor, target: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        n = len(c)
        # drawn on the CPU's generator whatever the device: the same noise for the same seed
        x0 = torch.randn(n, self.act_dim, generator=gen).to(c.device)
        tau = torch.rand(n, generator=gen).to(c.device)
        xt = (1 - tau[:, None]) * x0 + tau[:, None] * target
        return F.mse_loss(self.velocity(c, xt, tau), target - x0)

    def sample(self, c: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        x = torch.randn(len(c), self.act_dim, generator=gen).to(c.device)
        for i in range(self.steps):
            tau = torch.full((len(c),), i / self.steps, device=c.device)
            x = x + self.velocity(c, x, tau) / self.steps
        return x


def make_head(cfg, cond_dim: int, act_dim: int) -> nn.Module:
    """The head ``cfg.head`` names in :data:`~grounding.policy.configuration.POLICY_HEADS`."""
    from grounding.policy.configuration import POLICY_HEADS
    from sim.lazy import resolve

    if cfg.head not in POLICY_HEADS:
        raise ValueError(f"unknown policy head {cfg.head!r}; use {' or '.join(sorted(POLICY_HEADS))}")
    return resolve(POLICY_HEADS[cfg.head])(cond_dim, act_dim, cfg)
