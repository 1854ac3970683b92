"""Pieces both learners use: MLPs, per-attacker networks, running normalisers."""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}


def mlp(sizes, activation: str, out_gain: float = None) -> nn.Sequential:
    """Linear layers with `activation` between them. out_gain: orthogonal init of every
    layer (sqrt(2) hidden, out_gain last, zero biases) as CleanRL does; None: torch's default."""
    layers = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layer = nn.Linear(a, b)
        last = i == len(sizes) - 2
        if out_gain is not None:
            nn.init.orthogonal_(layer.weight, out_gain if last else np.sqrt(2))
            nn.init.zeros_(layer.bias)
        layers.append(layer)
        if not last:
            layers.append(ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


class PerAttacker(nn.Module):
    """One network shared by all attackers, or one each: (B, A, in) -> (B, A, out)."""

    def __init__(self, make, count: int):
        super().__init__()
        self.nets = nn.ModuleList(make() for _ in range(count))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if len(self.nets) == 1:
            return self.nets[0](x)
        return torch.stack([self.nets[a](x[:, a]) for a in range(x.shape[1])], dim=1)


def per_attacker(param: torch.Tensor, attackers: int) -> torch.Tensor:
    """A (1 or A, ...) parameter as (A, ...): the shared row for every attacker, or one each."""
    return param.expand(attackers, *param.shape[1:]) if param.shape[0] == 1 else param


class RunningNorm:
    """Running mean and variance (Chan's parallel update, float64), applied in float32."""

    def __init__(self, shape=()):
        self.mean = np.zeros(shape)
        self.var = np.ones(shape)
        self.count = 1e-4
        self._cache = None

    def update(self, x: np.ndarray) -> None:
        x = np.asarray(x, np.float64).reshape((-1,) + self.mean.shape)
        n, mean, var = x.shape[0], x.mean(0), x.var(0)
        delta, total = mean - self.mean, self.count + n
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + var * n + delta ** 2 * self.count * n / total) / total
        self.count = total
        self._cache = None

    def _scale(self):
        if self._cache is None:
            self._cache = (self.mean.astype(np.float32), np.sqrt(self.var + 1e-8).astype(np.float32))
        return self._cache

    def __call__(self, x: np.ndarray, clip: float = 10.0) -> np.ndarray:
        mean, std = self._scale()
        return np.clip((np.asarray(x, np.float32) - mean) / std, -clip, clip)

    @property
    def std(self) -> np.ndarray:
        return self._scale()[1]

    def state_dict(self) -> dict:
        return {"mean": self.mean.copy(), "var": self.var.copy(), "count": self.count}

    def load_state_dict(self, s: dict) -> None:
        self.mean, self.var, self.count = s["mean"].copy(), s["var"].copy(), s["count"]
        self._cache = None
