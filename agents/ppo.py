"""PPO for the attackers, with parameter sharing and an optional centralised critic (MAPPO).

Read top to bottom like CleanRL's ppo_continuous_action.py, batched over N
environments x A attackers. Every control step is stored; after `rollout_steps`
steps the rollout gets GAE(lambda) advantages and `epochs` passes of `minibatches`
minibatches of the clipped surrogate objective, a (clipped) value loss and an
entropy bonus. Each attacker is one PPO sample with the team reward.

- Policy: Gaussian with a state-independent log std (CleanRL); the action is the
  sample clipped to [-1, 1] (CleanRL) or its tanh (`squash`); the log-probability
  is that of the sample.
- Critic: decentralised V(o_a), or centralised V(o_a, o_others) with
  `centralized_critic` (MAPPO's agent-specific global state: own view first).
- Truncation: at the time limit the reward gets + gamma V(final observation), so the
  time limit is not learned as the end of the world.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np
import torch
from torch import nn

from agents.base import OBS_NORMS, Agent, Transition, fused_kernel, one_of, positive, register, without_moments
from agents.networks import ACTIVATIONS, ObsNorm, PerAttacker, RunningNorm, mlp, per_attacker
from config_error import ConfigError

# how a Gaussian sample u becomes an action in [-1, 1]. The log-probability is u's: the
# tanh Jacobian depends on u only, so it cancels in PPO's ratio.
SQUASH = {"clip": lambda u: np.clip(u, -1.0, 1.0), "tanh": np.tanh}


@dataclass
class PPOConfig:
    """conf/agent/ppo.yaml says where each default comes from."""
    name: str = "ppo"
    actor_hidden: List[int] = field(default_factory=lambda: [128, 128])
    critic_hidden: List[int] = field(default_factory=lambda: [128, 128])
    activation: str = "tanh"
    shared_policy: bool = True
    centralized_critic: bool = False
    rollout_steps: int = 128
    epochs: int = 8
    minibatches: int = 8
    lr: float = 3e-4
    lr_anneal_steps: int = 0
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_coef: float = 0.2
    clip_value: bool = True
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: Optional[float] = None
    normalize_advantage: bool = True
    normalize_obs: bool = True
    obs_norm: str = "slots"  # slots: agents/networks.ObsNorm's stage-safe statistics; plain: one per column
    normalize_reward: bool = True
    value_norm: bool = False
    init_std: float = 0.6
    min_std: float = 0.0  # a floor under the std (0: none); the log std is clamped, so below it no gradient
    squash: str = "tanh"
    bootstrap_truncated: bool = True
    bf16: bool = False
    fused: bool = False  # Adam's fused kernel: exactly rounded square roots (docs/reference/agent.md)


@register("ppo", PPOConfig)
class PPO(Agent):

    stats_keys = ("policy_loss", "value_loss", "entropy", "approx_kl", "clipfrac", "explained_variance",
                  "std", "lr", "epochs")

    @staticmethod
    def validate(cfg: PPOConfig) -> None:
        one_of(cfg, "activation", ACTIVATIONS)
        one_of(cfg, "obs_norm", OBS_NORMS)
        one_of(cfg, "squash", SQUASH)
        positive(cfg, "rollout_steps", "epochs", "minibatches", "lr", "clip_coef", "max_grad_norm", "init_std")
        for key in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(cfg, key) <= 1.0:
                raise ConfigError(f"agent.{key}={getattr(cfg, key)}: must be in [0, 1]")
        if cfg.lr_anneal_steps < 0 or cfg.ent_coef < 0 or cfg.vf_coef < 0:
            raise ConfigError("agent.lr_anneal_steps, agent.ent_coef and agent.vf_coef must be >= 0")
        if not 0.0 <= cfg.min_std < cfg.init_std:
            raise ConfigError(f"agent.min_std={cfg.min_std}: must be >= 0 and below agent.init_std={cfg.init_std}")
        if cfg.target_kl is not None and cfg.target_kl <= 0:
            raise ConfigError(f"agent.target_kl={cfg.target_kl}: must be > 0 or null")

    def __init__(self, cfg: PPOConfig, obs_dim: int, num_envs: int, num_attackers: int = 2,
                 act_dim: int = 3, seed: int = 0, obs_spec=None):
        super().__init__(cfg, obs_dim, num_envs, num_attackers, act_dim, seed)
        self.validate(cfg)
        torch.manual_seed(seed)
        n = 1 if cfg.shared_policy else num_attackers
        critic_in = obs_dim * (num_attackers if cfg.centralized_critic else 1)
        # CleanRL's initialisation: orthogonal, gain 0.01 on the policy's last layer, 1 on the critic's
        self.actor = PerAttacker(lambda: mlp([obs_dim, *cfg.actor_hidden, act_dim], cfg.activation, 0.01), n)
        self.critic = PerAttacker(lambda: mlp([critic_in, *cfg.critic_hidden, 1], cfg.activation, 1.0), n)
        self.log_std = nn.Parameter(torch.full((n, act_dim), float(np.log(cfg.init_std))))
        self._new_optimizer()
        self.obs_norm = ObsNorm(obs_dim, obs_spec if cfg.obs_norm == "slots" else None)
        self.ret_norm = RunningNorm(())  # reward scaling: the running std of discounted returns
        self.value_norm = RunningNorm(())  # MAPPO's value normalisation of the critic's targets
        self.rng = np.random.default_rng(seed)
        self.env_steps = 0
        self.start_stage(num_envs, 0, reset_optimizer=False)

    def parameters(self):
        """Every trained tensor (also what the NaN check and gradient clipping cover)."""
        return [*self.actor.parameters(), *self.critic.parameters(), self.log_std]

    def _new_optimizer(self) -> None:
        self.opt = torch.optim.Adam(self.parameters(), lr=self.cfg.lr, eps=1e-5,  # CleanRL's eps
                                    **fused_kernel(self.cfg))

    def start_stage(self, num_envs: int, max_steps: int, reset_optimizer: bool) -> None:
        """The partial rollout of the last stage is dropped: its episodes were cut."""
        if reset_optimizer:
            self._new_optimizer()
        self.num_envs = num_envs
        self.buf = None
        self.cursor = 0
        self.discounted = np.zeros(num_envs)  # per-env discounted return, for reward scaling
        self.last = None

    def end_stage(self):
        return None

    # --- networks -----------------------------------------------------------------
    def _critic_input(self, x: torch.Tensor) -> torch.Tensor:
        """(B, A, D) -> (B, A, D) or, centralised, (B, A, A*D): own view first, then the others."""
        if not self.cfg.centralized_critic:
            return x
        A = x.shape[1]
        return torch.stack([torch.cat([x[:, (a + k) % A] for k in range(A)], -1) for a in range(A)], 1)

    def _critic_out(self, x: torch.Tensor) -> torch.Tensor:
        """The critic's own output, (B, A): normalised units with value_norm."""
        return self.critic(self._critic_input(x)).squeeze(-1)

    def _value(self, x: torch.Tensor, out: torch.Tensor = None) -> torch.Tensor:
        """Values in reward-scaled units, (B, A)."""
        v = self._critic_out(x) if out is None else out
        if self.cfg.value_norm:
            v = v * float(self.value_norm.std) + float(self.value_norm.mean)
        return v

    def _log_std(self, attackers: int) -> torch.Tensor:
        log_std = per_attacker(self.log_std, attackers)
        return log_std.clamp(min=float(np.log(self.cfg.min_std))) if self.cfg.min_std > 0 else log_std

    def _std(self, attackers: int) -> torch.Tensor:
        return self._log_std(attackers).exp()

    def _normalised(self, obs: np.ndarray) -> torch.Tensor:
        x = self.obs_norm(obs) if self.cfg.normalize_obs else np.asarray(obs, np.float32)
        return torch.from_numpy(x)

    # --- acting -----------------------------------------------------------------
    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.cfg.normalize_obs:
            self.obs_norm.update(obs)
        x = self._normalised(obs)
        mean, log_std = self.actor(x), self._log_std(x.shape[1])
        z = torch.from_numpy(self.rng.standard_normal(mean.shape, dtype=np.float32))
        u = mean + log_std.exp() * z
        logp = (-0.5 * z ** 2 - log_std - 0.5 * np.log(2 * np.pi)).sum(-1)  # Normal(mean, std) at u
        out = self._critic_out(x)
        self.last = (x, u, logp, self._value(x, out), out)
        return SQUASH[self.cfg.squash](u.numpy())

    @torch.no_grad()
    def values(self, obs: np.ndarray) -> np.ndarray:
        v = self._value(self._normalised(obs)).mean(1).double().numpy()
        return v * float(self.ret_norm.std) if self.cfg.normalize_reward else v  # back to reward units

    @torch.no_grad()
    def policy(self, obs: np.ndarray, greedy: bool, rng) -> np.ndarray:
        x = self._normalised(obs)
        mean = self.actor(x).numpy()
        if not greedy:
            mean = mean + self._std(x.shape[1]).numpy() * rng.standard_normal(mean.shape, dtype=np.float32)
        return SQUASH[self.cfg.squash](mean)

    # --- recording ----------------------------------------------------------------
    def record(self, tr: Transition):
        with torch.no_grad():
            next_value = self._record(tr)
        if next_value is None:
            return None

        def update():
            with self.update_context():
                return self._update(next_value)
        return update

    @torch.no_grad()
    def _record(self, tr: Transition) -> Optional[torch.Tensor]:
        """Store the step; at the rollout's end return the value to bootstrap from."""
        cfg = self.cfg
        x, u, logp, value, out = self.last
        reward = tr.reward.astype(np.float64)
        done = tr.done
        valid = np.ones(self.num_envs, bool) if tr.valid is None else np.asarray(tr.valid, bool)
        if cfg.normalize_reward:  # gymnasium's NormalizeReward, as in CleanRL
            self.discounted = self.discounted * cfg.gamma + reward
            if valid.any():  # the returns of the steps it learns from only
                self.ret_norm.update(self.discounted[valid])
            reward = reward / float(self.ret_norm.std)
            self.discounted[done] = 0.0
        reward = np.repeat(reward[:, None], x.shape[1], 1)  # the team reward, per attacker
        if cfg.bootstrap_truncated and tr.truncated.any():
            ids = np.flatnonzero(tr.truncated)
            final = self._value(self._normalised(tr.final_obs[ids])).numpy()
            reward[ids] += cfg.gamma * final
        if self.buf is None:
            T, N = cfg.rollout_steps, self.num_envs
            self.buf = {"x": torch.zeros((T,) + tuple(x.shape)), "u": torch.zeros((T,) + tuple(u.shape)),
                        "logp": torch.zeros((T,) + tuple(logp.shape)), "value": torch.zeros((T,) + tuple(value.shape)),
                        "out": torch.zeros((T,) + tuple(value.shape)),
                        "reward": torch.zeros((T,) + reward.shape), "done": torch.zeros((T, N)),
                        "valid": torch.ones((T, N), dtype=torch.bool)}
        t, b = self.cursor, self.buf
        b["x"][t], b["u"][t], b["logp"][t], b["value"][t], b["out"][t] = x, u, logp, value, out
        b["reward"][t] = torch.from_numpy(reward.astype(np.float32))
        b["done"][t] = torch.from_numpy(done.astype(np.float32))
        b["valid"][t] = torch.from_numpy(valid)
        self.cursor += 1
        self.env_steps += int(valid.sum())
        if self.cursor < cfg.rollout_steps:
            return None
        self.cursor = 0
        # the value after the rollout's last step (masked in GAE where an episode ended)
        return self._value(self._normalised(tr.final_obs))

    def _advantages(self, next_value: torch.Tensor):
        cfg, b = self.cfg, self.buf
        T = cfg.rollout_steps
        adv = torch.zeros_like(b["value"])
        last = torch.zeros_like(next_value)
        for t in range(T - 1, -1, -1):
            nonterminal = (1.0 - b["done"][t])[:, None]
            nv = next_value if t == T - 1 else b["value"][t + 1]
            delta = b["reward"][t] + cfg.gamma * nv * nonterminal - b["value"][t]
            last = delta + cfg.gamma * cfg.gae_lambda * nonterminal * last
            adv[t] = last
        return adv, adv + b["value"]

    # --- learning -----------------------------------------------------------------
    def _update(self, next_value: torch.Tensor) -> dict:
        cfg, b = self.cfg, self.buf
        if cfg.lr_anneal_steps:
            frac = max(0.0, 1.0 - self.env_steps / cfg.lr_anneal_steps)
            for g in self.opt.param_groups:
                g["lr"] = cfg.lr * frac
        adv, returns = self._advantages(next_value)
        flat = lambda k, v=None: (b[k] if v is None else v).reshape((-1,) + tuple(b[k].shape[2:]))
        x, u, old_logp, old_out = flat("x"), flat("u"), flat("logp"), flat("out")
        adv, returns = flat("value", adv), flat("value", returns)
        old_value = flat("value")
        if not b["valid"].all():  # learn from the environments its actions were played in only
            # (an episode boundary lies between an environment's scripted and learned episodes,
            # so GAE above never mixes them)
            keep = flat("valid")
            if not keep.any():
                return None
            x, u, old_logp, old_out, adv, returns, old_value = (
                v[keep] for v in (x, u, old_logp, old_out, adv, returns, old_value))
        if cfg.value_norm:
            self.value_norm.update(returns.numpy())
        total = x.shape[0]
        size = max(1, total // cfg.minibatches)
        stats = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "approx_kl": 0.0, "clipfrac": 0.0}
        count = 0
        for epoch in range(cfg.epochs):
            order = torch.from_numpy(self.rng.permutation(total))
            for start in range(0, total - size + 1, size):
                mb = order[start:start + size]
                mean = self.actor(x[mb]).float()  # .float(): bf16 autocast ends at the nets
                v_out = self.critic(self._critic_input(x[mb])).squeeze(-1).float()
                std = self._std(x.shape[1])
                dist = torch.distributions.Normal(mean, std, validate_args=False)
                logp = dist.log_prob(u[mb]).sum(-1)
                ratio = (logp - old_logp[mb]).exp()
                a = adv[mb]
                if cfg.normalize_advantage:
                    a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio, -a * ratio.clamp(1 - cfg.clip_coef, 1 + cfg.clip_coef)).mean()
                v_loss = self._value_loss(v_out, returns[mb], old_out[mb])
                entropy = dist.entropy().sum(-1).mean()
                loss = pg_loss - cfg.ent_coef * entropy + cfg.vf_coef * v_loss
                self.opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.parameters(), cfg.max_grad_norm)
                self.opt.step()
                with torch.no_grad():
                    log_ratio = logp - old_logp[mb]
                    kl = float(((ratio - 1) - log_ratio).mean())  # the unbiased estimator CleanRL logs
                    stats["approx_kl"] += kl
                    stats["clipfrac"] += float(((ratio - 1).abs() > cfg.clip_coef).float().mean())
                stats["policy_loss"] += float(pg_loss.detach())
                stats["value_loss"] += float(v_loss.detach())
                stats["entropy"] += float(entropy.detach())
                count += 1
            if cfg.target_kl is not None and kl > cfg.target_kl:
                break
        stats = {k: v / max(count, 1) for k, v in stats.items()}
        var = float(returns.var())
        stats["explained_variance"] = float("nan") if var == 0 else 1 - float((returns - old_value).var()) / var
        stats.update(std=float(self._std(1).detach().mean()), lr=self.opt.param_groups[0]["lr"],
                     epochs=epoch + 1)
        return stats

    def _value_loss(self, v_out, target, old_out):
        """0.5 (V - target)^2 in the critic's own units (normalised targets with value_norm),
        clipped as CleanRL does around the critic's outputs at act time: stored as output, not
        as a de-normalised value, so new value_norm statistics do not move the centre."""
        if self.cfg.value_norm:
            target = (target - float(self.value_norm.mean)) / float(self.value_norm.std)
        loss = (v_out - target) ** 2
        if self.cfg.clip_value:
            clipped = old_out + (v_out - old_out).clamp(-self.cfg.clip_coef, self.cfg.clip_coef)
            loss = torch.max(loss, (clipped - target) ** 2)
        return 0.5 * loss.mean()

    # --- checkpointing ----------------------------------------------------------
    def mid_rollout(self) -> int:
        return self.cursor

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "log_std": self.log_std.detach().clone(), "opt": self.opt.state_dict(),
                "obs_norm": self.obs_norm.state_dict(), "ret_norm": self.ret_norm.state_dict(),
                "value_norm": self.value_norm.state_dict(), "rng": self.rng.bit_generator.state,
                "env_steps": self.env_steps, "cursor": self.cursor,
                # the rollout's filled steps only: the rest is rewritten before it is used
                "buf": None if self.buf is None else {k: v[:self.cursor].clone() for k, v in self.buf.items()},
                "discounted": self.discounted.copy(), "num_envs": self.num_envs}

    def policy_state(self) -> dict:
        return {**self.state_dict(), "opt": without_moments(self.opt), "buf": None, "cursor": 0}

    def load_state_dict(self, s: dict) -> None:
        s = copy.deepcopy(s)  # nothing shared with the source (optimisers load by reference)
        self.actor.load_state_dict(s["actor"])
        self.critic.load_state_dict(s["critic"])
        with torch.no_grad():
            self.log_std.copy_(s["log_std"])
        self.opt.load_state_dict(s["opt"])
        for key in ("obs_norm", "ret_norm", "value_norm"):
            getattr(self, key).load_state_dict(s[key])
        self.rng.bit_generator.state = s["rng"]
        self.env_steps, self.buf, self.cursor = s["env_steps"], s["buf"], s["cursor"]
        if self.buf is not None:  # back to the whole rollout (checkpoints before this held it all)
            T = self.cfg.rollout_steps
            self.buf = {k: torch.cat([v, v.new_zeros((T - len(v),) + tuple(v.shape[1:]))]) for k, v in self.buf.items()}
            self.buf.setdefault("valid", torch.ones(self.buf["done"].shape, dtype=torch.bool))  # checkpoints before masks
        self.discounted, self.num_envs = s["discounted"].copy(), s["num_envs"]
