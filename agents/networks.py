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


class ObsNorm(RunningNorm):
    """Observation normalisation that survives a stage change (envs.layout.ObsSpec).

    Columns of known 0..1 range (presence and history flags) pass unchanged. A defender
    slot's statistics come from rows where that defender is present only, and an absent
    slot normalises to exactly 0; until a slot has been seen present it borrows the
    teammate's position and velocity statistics (the same quantities in the same frame).
    Without this, a slot that was constant zero through stage 0 has a std at the floor and
    maps to the clip value when its defender appears. spec None: plain RunningNorm.
    """

    def __init__(self, dim: int, spec=None):
        super().__init__((dim,))
        self.spec = spec
        self.count = np.full(dim, 1e-4)  # per column: slot columns count present rows only

    def update(self, x: np.ndarray) -> None:
        if self.spec is None:
            return super().update(x)
        x = np.asarray(x, np.float64).reshape(-1, self.mean.shape[0])
        w = np.ones_like(x)
        for present, cols in self.spec.slots:
            w[:, cols] = (x[:, present] > 0.5)[:, None]
        n = w.sum(0)
        mean = (w * x).sum(0) / np.maximum(n, 1)
        var = (w * (x - mean) ** 2).sum(0) / np.maximum(n, 1)
        delta, total = mean - self.mean, self.count + n
        seen = n > 0
        self.var = np.where(seen, (self.var * self.count + var * n + delta ** 2 * self.count * n / total) / total,
                            self.var)
        self.mean = np.where(seen, self.mean + delta * n / total, self.mean)
        self.count = total
        self._cache = None

    def _scale(self):
        if self._cache is None and self.spec is not None:
            mean, std = self.mean.copy(), np.sqrt(self.var + 1e-8)
            fixed = list(self.spec.fixed)
            mean[fixed], std[fixed] = 0.0, 1.0
            mate = list(self.spec.teammate)
            for _, cols in self.spec.slots:
                if self.count[cols[0]] < 1:  # never seen present
                    mean[list(cols)], std[list(cols)] = mean[mate], std[mate]
            self._cache = (mean.astype(np.float32), std.astype(np.float32))
        return super()._scale()

    def load_state_dict(self, s: dict) -> None:
        super().load_state_dict(s)
        self.count = np.broadcast_to(self.count, self.mean.shape).copy()  # a scalar before ObsNorm

    def __call__(self, x: np.ndarray, clip: float = 10.0) -> np.ndarray:
        out = super().__call__(x, clip)
        if self.spec is not None:
            for present, cols in self.spec.slots:
                out[..., list(cols)] *= np.asarray(x)[..., present:present + 1] > 0.5
        return out
