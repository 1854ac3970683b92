"""REINFORCE with a learned state-value baseline (the paper's learner), batched.

Acting: one forward pass for every attacker of every environment. Each action is
a = tanh(u), u ~ N(mean(s), std); the log-probability includes the tanh
correction, so it is the density of the action actually executed.
Learning: when an environment's episode ends, its steps get Monte-Carlo returns
G_t; an update uses every episode that ended since the last one:
policy loss -mean(log pi(a|s) (G - V(s))), value loss mean((G - V(s))^2).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

import numpy as np
import torch
from torch import nn

from envs.config import ConfigError

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}
OPTIMIZERS = {"rmsprop": torch.optim.RMSprop, "adam": torch.optim.Adam, "sgd": torch.optim.SGD}


@dataclass
class AgentConfig:
    name: str = "reinforce"
    policy_hidden: List[int] = field(default_factory=lambda: [810, 220, 60])
    value_hidden: List[int] = field(default_factory=lambda: [810, 63, 5])
    activation: str = "tanh"
    gamma: float = 0.99
    policy_optimizer: str = "rmsprop"
    value_optimizer: str = "adam"
    policy_lr: float = 1e-4
    value_lr: float = 1e-3
    init_std: float = 0.6
    learn_std: bool = True
    shared_policy: bool = True
    normalize_obs: bool = True
    episodes_per_update: int = 1
    max_grad_norm: float = 10.0


def validate_agent(cfg: AgentConfig) -> AgentConfig:
    for key, table in (("activation", ACTIVATIONS), ("policy_optimizer", OPTIMIZERS),
                       ("value_optimizer", OPTIMIZERS)):
        if getattr(cfg, key) not in table:
            raise ConfigError(f"agent.{key}={getattr(cfg, key)!r}: allowed {', '.join(table)}")
    if not 0.0 <= cfg.gamma <= 1.0:
        raise ConfigError(f"agent.gamma={cfg.gamma}: must be in [0, 1]")
    for key in ("policy_lr", "value_lr", "init_std"):
        if not getattr(cfg, key) > 0:
            raise ConfigError(f"agent.{key}={getattr(cfg, key)}: must be > 0")
    if cfg.episodes_per_update < 1:
        raise ConfigError(f"agent.episodes_per_update={cfg.episodes_per_update}: must be >= 1")
    return cfg


def mlp(sizes, activation) -> nn.Sequential:
    layers = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


class RunningNorm(nn.Module):
    """Running mean and variance of observations (a buffer, so it is checkpointed)."""

    def __init__(self, dim: int):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(dim, dtype=torch.float64))
        self.register_buffer("count", torch.tensor(1e-4, dtype=torch.float64))

    def update(self, x: np.ndarray) -> None:
        x = torch.as_tensor(x, dtype=torch.float64)
        n, mean, var = x.shape[0], x.mean(0), x.var(0, unbiased=False)
        delta, total = mean - self.mean, self.count + n
        self.mean += delta * n / total
        self.var = (self.var * self.count + var * n + delta ** 2 * self.count * n / total) / total
        self.count = total

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return ((x - self.mean) / torch.sqrt(self.var + 1e-8)).clamp(-10, 10).float()


class Learner(nn.Module):
    """Policy and value network(s) for one or each attacker."""

    def __init__(self, cfg: AgentConfig, obs_dim: int, act_dim: int, num_attackers: int):
        super().__init__()
        n = 1 if cfg.shared_policy else num_attackers
        self.norm = RunningNorm(obs_dim)
        self.policies = nn.ModuleList(mlp([obs_dim, *cfg.policy_hidden, act_dim], cfg.activation) for _ in range(n))
        self.values = nn.ModuleList(mlp([obs_dim, *cfg.value_hidden, 1], cfg.activation) for _ in range(n))
        self.log_std = nn.Parameter(torch.full((n, act_dim), float(np.log(cfg.init_std))),
                                    requires_grad=cfg.learn_std)

    def _per_attacker(self, nets, x: torch.Tensor) -> torch.Tensor:
        """x (B, A, D) -> (B, A, out): attacker a uses net a (or the shared net)."""
        if len(nets) == 1:
            return nets[0](x)
        return torch.stack([nets[a](x[:, a]) for a in range(x.shape[1])], dim=1)

    def dist(self, obs: torch.Tensor):
        x = self.norm(obs)
        mean = self._per_attacker(self.policies, x)
        std = self.log_std.exp().expand(obs.shape[1], -1) if len(self.policies) == 1 else self.log_std.exp()
        return mean, std

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self._per_attacker(self.values, self.norm(obs)).squeeze(-1)


def tanh_log_prob(u: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    # no argument validation: a non-finite mean must give a non-finite loss, which the
    # orchestrator turns into its "NaN in the learner" stop, not a ValueError here
    normal = torch.distributions.Normal(mean, std, validate_args=False)
    # log|d tanh(u)/du| = 2 (log 2 - u - softplus(-2u)), numerically stable
    correction = 2 * (np.log(2.0) - u - nn.functional.softplus(-2 * u))
    return (normal.log_prob(u) - correction).sum(-1)


class Reinforce:
    """The batched REINFORCE agent: act, record steps, finish episodes, update."""

    def __init__(self, cfg: AgentConfig, obs_dim: int, num_envs: int, num_attackers: int = 2,
                 act_dim: int = 3, seed: int = 0):
        validate_agent(cfg)
        self.cfg = cfg
        torch.manual_seed(seed)
        self.net = Learner(cfg, obs_dim, act_dim, num_attackers)
        self.rng = np.random.default_rng(seed)
        self.act_dim = act_dim
        self.reset_optimizers()
        self.resize(num_envs)

    def reset_optimizers(self) -> None:
        policy_params = list(self.net.policies.parameters()) + ([self.net.log_std] if self.cfg.learn_std else [])
        self.policy_opt = OPTIMIZERS[self.cfg.policy_optimizer](policy_params, lr=self.cfg.policy_lr)
        self.value_opt = OPTIMIZERS[self.cfg.value_optimizer](self.net.values.parameters(), lr=self.cfg.value_lr)

    def resize(self, num_envs: int, max_steps: int = 400) -> None:
        """Drop in-progress episodes (a new stage starts fresh environments). Steps are kept
        in (max_steps, N, ...) arrays with one write cursor per environment, so recording
        a step is one vectorised write for all environments."""
        self.num_envs, self.max_steps = num_envs, max_steps
        self.buf = None  # allocated on the first record, when shapes are known
        self.cursor = np.zeros(num_envs, int)
        self.pending = []  # finished episodes: (obs (T, A, D), u (T, A, 3), returns (T,))

    # --- acting ---------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray, greedy: bool = False, rng=None):
        """obs (N, A, D) -> (actions in [-1, 1], pre-squash u), both (N, A, 3)."""
        mean, std = self.net.dist(torch.as_tensor(obs, dtype=torch.float64))
        mean, std = mean.numpy().astype(np.float64), std.numpy().astype(np.float64)
        if greedy:
            u = mean
        else:
            u = mean + std * (rng or self.rng).standard_normal(mean.shape)
        return np.tanh(u), u

    def observe(self, obs: np.ndarray) -> None:
        if self.cfg.normalize_obs:
            self.net.norm.update(obs.reshape(-1, obs.shape[-1]))

    def record(self, obs: np.ndarray, u: np.ndarray, reward: np.ndarray) -> None:
        if self.buf is None:
            shape = (self.max_steps, self.num_envs)
            self.buf = {"obs": np.zeros(shape + obs.shape[1:]), "u": np.zeros(shape + u.shape[1:]),
                        "reward": np.zeros(shape)}
        envs = np.arange(self.num_envs)
        self.buf["obs"][self.cursor, envs] = obs
        self.buf["u"][self.cursor, envs] = u
        self.buf["reward"][self.cursor, envs] = reward
        self.cursor += 1

    def finish(self, i: int) -> int:
        """Environment i's episode ended: queue it, with its returns, for an update.
        Returns the episode's length in steps."""
        T = self.cursor[i]
        rewards = self.buf["reward"][:T, i]
        returns = np.zeros(T)
        g = 0.0
        for t in range(T - 1, -1, -1):
            g = rewards[t] + self.cfg.gamma * g
            returns[t] = g
        self.pending.append((self.buf["obs"][:T, i].copy(), self.buf["u"][:T, i].copy(), returns))
        self.cursor[i] = 0
        return int(T)

    # --- learning ---------------------------------------------------------------
    def ready(self) -> bool:
        return len(self.pending) >= self.cfg.episodes_per_update

    def update(self) -> dict:
        obs = torch.as_tensor(np.concatenate([p[0] for p in self.pending]), dtype=torch.float64)
        u = torch.as_tensor(np.concatenate([p[1] for p in self.pending]), dtype=torch.float32)
        ret = torch.as_tensor(np.concatenate([p[2] for p in self.pending]), dtype=torch.float32)
        ret = ret[:, None].expand(-1, obs.shape[1])  # the team reward: same return for each attacker
        self.pending = []
        value = self.net.value(obs)
        mean, std = self.net.dist(obs)
        logp = tanh_log_prob(u, mean, std)
        advantage = (ret - value).detach()
        policy_loss = -(logp * advantage).mean()
        value_loss = ((ret - value) ** 2).mean()
        for opt, loss, params in ((self.policy_opt, policy_loss, self.net.policies.parameters()),
                                  (self.value_opt, value_loss, self.net.values.parameters())):
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(list(params), self.cfg.max_grad_norm)
            opt.step()
        return {"policy_loss": float(policy_loss.detach()), "value_loss": float(value_loss.detach()),
                "std": float(self.net.log_std.detach().exp().mean())}

    def finite(self) -> bool:
        return all(torch.isfinite(p).all() for p in self.net.parameters())

    # --- checkpointing ----------------------------------------------------------
    def state_dict(self) -> dict:
        return {"net": self.net.state_dict(), "policy_opt": self.policy_opt.state_dict(),
                "value_opt": self.value_opt.state_dict(), "rng": self.rng.bit_generator.state,
                "buf": self.buf, "cursor": self.cursor, "max_steps": self.max_steps, "pending": self.pending}

    def load_state_dict(self, state: dict) -> None:
        self.net.load_state_dict(state["net"])
        self.policy_opt.load_state_dict(state["policy_opt"])
        self.value_opt.load_state_dict(state["value_opt"])
        self.rng.bit_generator.state = state["rng"]
        self.buf, self.cursor, self.max_steps = state["buf"], state["cursor"], state["max_steps"]
        self.num_envs = len(self.cursor)
        self.pending = state["pending"]
