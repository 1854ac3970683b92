"""REINFORCE with a learned state-value baseline (the paper's learner), batched.

Acting: one forward pass for every attacker of every environment. Each action is
a = tanh(u), u ~ N(mean(s), std); the log-probability includes the tanh
correction, so it is the density of the action actually executed.
Learning: when an environment's episode ends, its steps get Monte-Carlo returns
G_t; an update uses every episode that ended since the last one:
policy loss -mean(log pi(a|s) (G - V(s))), value loss mean((G - V(s))^2).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import List

import numpy as np
import torch
from torch import nn

from agents.base import OBS_NORMS, Agent, Transition, fused_kernel, one_of, positive, register, without_moments
from agents.networks import ACTIVATIONS, ObsNorm, PerAttacker, mlp, per_attacker
from config_error import ConfigError

OPTIMIZERS = {"rmsprop": torch.optim.RMSprop, "adam": torch.optim.Adam, "sgd": torch.optim.SGD}
# N environments end episodes at different times, so an episode's early steps were taken by a
# policy many updates older than the one that learns from them. truncated_is weights each
# step's term by min(1, pi_now / pi_behaviour) (IMPALA's truncation), which undoes that.
OFF_POLICY = ("none", "truncated_is")


@dataclass
class ReinforceConfig:
    """conf/agent/reinforce.yaml says where each default comes from."""
    name: str = "reinforce"
    policy_hidden: List[int] = field(default_factory=lambda: [810, 220, 60])
    value_hidden: List[int] = field(default_factory=lambda: [810, 63, 5])
    activation: str = "tanh"
    gamma: float = 0.99
    policy_optimizer: str = "rmsprop"
    value_optimizer: str = "adam"
    policy_lr: float = 1e-4
    value_lr: float = 1e-3
    init_std: float = 1.0
    orthogonal_init: bool = False
    learn_std: bool = True
    shared_policy: bool = True
    normalize_obs: bool = True
    obs_norm: str = "slots"  # slots: agents/networks.ObsNorm's stage-safe statistics; plain: one per column
    normalize_advantage: bool = True
    off_policy: str = "truncated_is"
    episodes_per_update: int = 16  # 4 collapsed on Env 1 (README, Fig. 5 at full budget)
    max_grad_norm: float = 10.0
    bf16: bool = False
    fused: bool = False  # Adam's and SGD's fused kernels (no RMSprop): docs/reference/agent.md


def log_probs(u: torch.Tensor, mean: torch.Tensor, std: torch.Tensor):
    """(log-density of the executed action tanh(u), log-density of u). The first is trained;
    the second compares policies (the tanh term depends on u only and cancels in ratios)."""
    # no argument validation: a non-finite mean must give a non-finite loss, which the
    # orchestrator turns into its "NaN in the learner" stop, not a ValueError here
    normal = torch.distributions.Normal(mean, std, validate_args=False).log_prob(u)
    # log|d tanh(u)/du| = 2 (log 2 - u - softplus(-2u)), numerically stable
    correction = 2 * (np.log(2.0) - u - nn.functional.softplus(-2 * u))
    return (normal - correction).sum(-1), normal.sum(-1)


@register("reinforce", ReinforceConfig)
class Reinforce(Agent):
    """The batched REINFORCE agent: act, record steps, finish episodes, update."""

    stats_keys = ("policy_loss", "value_loss", "std", "advantage_std", "return_mean",
                  "policy_grad_norm", "value_grad_norm", "episodes", "behaviour_kl", "is_weight")

    @staticmethod
    def validate(cfg: ReinforceConfig) -> None:
        one_of(cfg, "activation", ACTIVATIONS)
        one_of(cfg, "obs_norm", OBS_NORMS)
        one_of(cfg, "policy_optimizer", OPTIMIZERS)
        one_of(cfg, "value_optimizer", OPTIMIZERS)
        one_of(cfg, "off_policy", OFF_POLICY)
        if cfg.fused and "rmsprop" in (cfg.policy_optimizer, cfg.value_optimizer):
            raise ConfigError("agent.fused=true: torch has no fused RMSprop (agent.policy_optimizer="
                              f"{cfg.policy_optimizer}, agent.value_optimizer={cfg.value_optimizer}); "
                              "use adam or sgd for both")
        if not 0.0 <= cfg.gamma <= 1.0:
            raise ConfigError(f"agent.gamma={cfg.gamma}: must be in [0, 1]")
        positive(cfg, "policy_lr", "value_lr", "init_std", "episodes_per_update", "max_grad_norm")

    def __init__(self, cfg: ReinforceConfig, obs_dim: int, num_envs: int, num_attackers: int = 2,
                 act_dim: int = 3, seed: int = 0, obs_spec=None):
        super().__init__(cfg, obs_dim, num_envs, num_attackers, act_dim, seed)
        self.validate(cfg)
        torch.manual_seed(seed)
        n = 1 if cfg.shared_policy else num_attackers
        # orthogonal_init: CleanRL's (gain 0.01 on the policy's output), so the first policy's mean
        # is near 0 everywhere and it explores without a bias; else torch's default
        gains = (0.01, 1.0) if cfg.orthogonal_init else (None, None)
        self.policy_net = PerAttacker(lambda: mlp([obs_dim, *cfg.policy_hidden, act_dim], cfg.activation,
                                                  gains[0]), n)
        self.value_net = PerAttacker(lambda: mlp([obs_dim, *cfg.value_hidden, 1], cfg.activation, gains[1]), n)
        self.log_std = nn.Parameter(torch.full((n, act_dim), float(np.log(cfg.init_std))),
                                    requires_grad=cfg.learn_std)
        self.norm = ObsNorm(obs_dim, obs_spec if cfg.obs_norm == "slots" else None)
        self.rng = np.random.default_rng(seed)
        self.reset_optimizers()
        self.start_stage(num_envs, 400, reset_optimizer=False)

    def reset_optimizers(self) -> None:
        policy_params = list(self.policy_net.parameters()) + ([self.log_std] if self.cfg.learn_std else [])
        self.policy_opt = OPTIMIZERS[self.cfg.policy_optimizer](policy_params, lr=self.cfg.policy_lr,
                                                                 **fused_kernel(self.cfg))
        self.value_opt = OPTIMIZERS[self.cfg.value_optimizer](self.value_net.parameters(), lr=self.cfg.value_lr,
                                                               **fused_kernel(self.cfg))

    def start_stage(self, num_envs: int, max_steps: int, reset_optimizer: bool) -> None:
        """Drop in-progress episodes. Steps are kept in (max_steps, N, ...) arrays with one
        write cursor per environment, so recording a step is one write for all of them."""
        if reset_optimizer:
            self.reset_optimizers()
        self.num_envs, self.max_steps = num_envs, max_steps
        self.buf = None  # allocated on the first step, when shapes are known
        self.cursor = np.zeros(num_envs, int)
        self.pending = []  # finished episodes: (obs (T, A, D), u (T, A, act), returns (T,), logp (T, A))
        self.last = None  # (normalised obs, u) of the latest act()

    def parameters(self):
        return [*self.policy_net.parameters(), *self.value_net.parameters(), self.log_std]

    # --- acting ---------------------------------------------------------------
    def _std(self, attackers: int) -> torch.Tensor:
        return per_attacker(self.log_std, attackers).exp()

    def _normalised(self, obs: np.ndarray) -> np.ndarray:
        return self.norm(obs) if self.cfg.normalize_obs else np.asarray(obs, np.float32)

    @torch.no_grad()
    def _sample(self, x: np.ndarray, greedy: bool, rng):
        """(u, log-density of u without the tanh term, which cancels in ratios)."""
        mean = self.policy_net(torch.from_numpy(x)).numpy()
        if greedy:
            return mean, None
        log_std = per_attacker(self.log_std.detach(), mean.shape[1]).numpy()
        z = rng.standard_normal(mean.shape, dtype=np.float32)
        logp = (-0.5 * z ** 2 - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)
        return mean + np.exp(log_std) * z, logp

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.cfg.normalize_obs:
            self.norm.update(obs)
        x = self._normalised(obs)
        u, logp = self._sample(x, False, self.rng)
        self.last = (x, u, logp)
        return np.tanh(u)

    @torch.no_grad()
    def values(self, obs: np.ndarray) -> np.ndarray:
        return self.value_net(torch.from_numpy(self._normalised(obs))).squeeze(-1).mean(1).double().numpy()

    def policy(self, obs: np.ndarray, greedy: bool, rng) -> np.ndarray:
        return np.tanh(self._sample(self._normalised(obs), greedy, rng)[0])

    # --- recording --------------------------------------------------------------
    def record(self, tr: Transition):
        x, u, logp = self.last
        if self.buf is None:
            shape = (self.max_steps, self.num_envs)
            self.buf = {"obs": np.zeros(shape + x.shape[1:], np.float32),
                        "u": np.zeros(shape + u.shape[1:], np.float32),
                        "logp": np.zeros(shape + logp.shape[1:], np.float32), "reward": np.zeros(shape)}
        envs = np.arange(self.num_envs)
        self.buf["obs"][self.cursor, envs] = x
        self.buf["u"][self.cursor, envs] = u
        self.buf["logp"][self.cursor, envs] = logp
        self.buf["reward"][self.cursor, envs] = tr.reward
        self.cursor += 1
        for i in np.flatnonzero(tr.done):
            if tr.valid is None or tr.valid[i]:
                self._finish(i)
            else:  # an episode its actions were not played in: dropped
                self.cursor[i] = 0
        return self._learn if len(self.pending) >= self.cfg.episodes_per_update else None

    def _finish(self, i: int) -> None:
        """Environment i's episode ended: queue it, with its returns, for an update."""
        T = self.cursor[i]
        rewards = self.buf["reward"][:T, i]
        returns = np.zeros(T)
        g = 0.0
        for t in range(T - 1, -1, -1):
            g = rewards[t] + self.cfg.gamma * g
            returns[t] = g
        self.pending.append((self.buf["obs"][:T, i].copy(), self.buf["u"][:T, i].copy(), returns,
                             self.buf["logp"][:T, i].copy()))
        self.cursor[i] = 0

    def end_stage(self):
        return self._learn() if self.pending else None

    # --- learning ---------------------------------------------------------------
    def _learn(self) -> dict:
        with self.update_context():
            return self._update()

    def _update(self) -> dict:
        x = torch.from_numpy(np.concatenate([p[0] for p in self.pending]))
        u = torch.from_numpy(np.concatenate([p[1] for p in self.pending]))
        ret = torch.as_tensor(np.concatenate([p[2] for p in self.pending]), dtype=torch.float32)
        ret = ret[:, None].expand(-1, x.shape[1])  # the team reward: same return for each attacker
        behaviour = torch.from_numpy(np.concatenate([p[3] for p in self.pending]))
        episodes = len(self.pending)
        self.pending = []
        value = self.value_net(x).squeeze(-1).float()  # .float(): bf16 autocast ends at the nets
        mean = self.policy_net(x).float()
        logp, gaussian = log_probs(u, mean, self._std(x.shape[1]))
        advantage = (ret - value).detach()
        if self.cfg.normalize_advantage and advantage.numel() > 1:
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        with torch.no_grad():  # how far the acting policies were from this one
            log_ratio = gaussian - behaviour
            weight = log_ratio.exp().clamp(max=1.0)
        if self.cfg.off_policy == "truncated_is":
            advantage = advantage * weight
        policy_loss = -(logp * advantage).mean()
        value_loss = ((ret - value) ** 2).mean()
        grads = {}
        for name, opt, loss, params in (
                ("policy", self.policy_opt, policy_loss, [p for g in self.policy_opt.param_groups for p in g["params"]]),
                ("value", self.value_opt, value_loss, list(self.value_net.parameters()))):
            opt.zero_grad()
            loss.backward()
            grads[name] = float(nn.utils.clip_grad_norm_(params, self.cfg.max_grad_norm))
            opt.step()
        return {"policy_loss": float(policy_loss.detach()), "value_loss": float(value_loss.detach()),
                "std": float(self.log_std.detach().exp().mean()), "advantage_std": float(advantage.std()),
                "return_mean": float(ret.mean()), "policy_grad_norm": grads["policy"],
                "value_grad_norm": grads["value"], "episodes": episodes,
                "behaviour_kl": float(-log_ratio.mean()), "is_weight": float(weight.mean())}

    # --- checkpointing ----------------------------------------------------------
    def state_dict(self) -> dict:
        return {"policy": self.policy_net.state_dict(), "value": self.value_net.state_dict(),
                "log_std": self.log_std.detach().clone(), "norm": self.norm.state_dict(),
                "policy_opt": self.policy_opt.state_dict(), "value_opt": self.value_opt.state_dict(),
                "rng": self.rng.bit_generator.state, "buf": self.buf, "cursor": self.cursor,
                "max_steps": self.max_steps, "pending": self.pending}

    def policy_state(self) -> dict:
        return {**self.state_dict(), "policy_opt": without_moments(self.policy_opt),
                "value_opt": without_moments(self.value_opt), "buf": None,
                "cursor": np.zeros_like(self.cursor), "pending": []}

    def load_state_dict(self, state: dict) -> None:
        state = copy.deepcopy(state)  # nothing shared with the source (optimisers load by reference)
        self.policy_net.load_state_dict(state["policy"])
        self.value_net.load_state_dict(state["value"])
        with torch.no_grad():
            self.log_std.copy_(state["log_std"])
        self.norm.load_state_dict(state["norm"])
        self.policy_opt.load_state_dict(state["policy_opt"])
        self.value_opt.load_state_dict(state["value_opt"])
        self.rng.bit_generator.state = state["rng"]
        self.buf, self.cursor, self.max_steps = state["buf"], state["cursor"], state["max_steps"]
        self.num_envs = len(self.cursor)
        self.pending = state["pending"]
