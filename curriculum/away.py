"""The away learner: a second agent from the agent registry that plays every defender whose
opponent is `learn`, from the defenders' own observations (envs/layout.py, away_pieces).

    python run.py env=env4 opponent=learn                     # both teams learn, with the attackers agent
    python run.py env=env4 opponent=learn agent=ppo +opponent.agent.lr=1e-4 opponent.schedule=alternate

`opponent.agent` is the away team's agent config: keys set there (added with Hydra's `+`) override
the attackers' own (`agent`), so by default both sides learn with the same settings; naming
another agent (`+opponent.agent.name=reinforce`) starts from that agent's own defaults instead. Its reward is
zero-sum: each step, minus the attackers' extrinsic reward (a counted goal is -10 for the
defenders), so shaping the attackers never pays the defenders.

Schedules: `simultaneous`, both teams learn every step; `alternate`, one team learns for
`team_change` training episodes while the other plays its current policy frozen (sampled, no
learning), then they swap (Unity ML-Agents' self-play, one team at a time); the attackers learn first.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np

from agents import AGENTS, Transition, agent_config, make_agent
from config_error import ConfigError
from envs import layout

SCHEDULES = ("simultaneous", "alternate")
REWARDS = ("zero_sum",)


@dataclass
class OpponentConfig:
    # the away team's agent: keys over the attackers' agent config ({}: the same learner)
    agent: Dict[str, Any] = field(default_factory=dict)
    reward: str = "zero_sum"  # zero_sum: minus the attackers' extrinsic reward, every step
    schedule: str = "simultaneous"  # simultaneous | alternate
    team_change: int = 1000  # alternate: training episodes before the learning team swaps


def away_agent_config(attackers: Dict[str, Any], away: Dict[str, Any]):
    """The away learner's typed agent config (ConfigError names a bad key as opponent.agent.*)."""
    attackers, away = dict(attackers or {}), dict(away or {})
    same = away.get("name", attackers.get("name")) == attackers.get("name")
    try:
        return agent_config({**attackers, **away} if same else away)
    except ConfigError as e:
        raise ConfigError(str(e).replace("agent.", "opponent.agent.", 1)) from None


def validate_opponent(cfg: OpponentConfig) -> None:
    if cfg.schedule not in SCHEDULES:
        raise ConfigError(f"opponent.schedule={cfg.schedule!r}: allowed {', '.join(SCHEDULES)}")
    if cfg.reward not in REWARDS:
        raise ConfigError(f"opponent.reward={cfg.reward!r}: allowed {', '.join(REWARDS)}")
    if isinstance(cfg.team_change, bool) or not isinstance(cfg.team_change, int) or cfg.team_change < 1:
        raise ConfigError(f"opponent.team_change={cfg.team_change!r}: must be a whole number of episodes >= 1")
    name = (cfg.agent or {}).get("name")
    if name is not None and name not in AGENTS:
        raise ConfigError(f"opponent.agent.name={name!r}: allowed {', '.join(sorted(AGENTS))}")


class AwayTeam:
    """The away learner in one run: acts for the learned defenders, takes their transitions,
    and keeps the schedule (which team learns now)."""

    def __init__(self, cfg: OpponentConfig, attacker_agent: Dict[str, Any], defenders: int, num_envs: int,
                 history: bool, seed: int, threads: int):
        self.cfg = cfg
        spec = layout.away_spec(history)
        self.agent = make_agent(away_agent_config(attacker_agent, cfg.agent), spec.dim, num_envs,
                                num_attackers=defenders, seed=seed, obs_spec=spec)
        self.agent.update_threads = threads
        self.rng = np.random.default_rng([seed, 41])  # a frozen team's sampled actions
        self.state = {"learning": "attackers" if cfg.schedule == "alternate" else "both", "since": 0}

    # --- the schedule -----------------------------------------------------------
    def learns(self, team: str) -> bool:
        """Does `team` ("attackers" or "defenders") learn now?"""
        return self.state["learning"] in ("both", team)

    def episodes_done(self, count: int) -> Optional[str]:
        """count training episodes ended; under `alternate`, the team that learns from now on
        when it swaps (else None)."""
        if self.cfg.schedule != "alternate" or count == 0:
            return None
        self.state["since"] += count
        if self.state["since"] < self.cfg.team_change:
            return None
        self.state["since"] = 0
        self.state["learning"] = "defenders" if self.state["learning"] == "attackers" else "attackers"
        return self.state["learning"]

    # --- acting and learning -------------------------------------------------------
    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.learns("defenders"):
            return self.agent.act(obs)
        return self.agent.policy(obs, greedy=False, rng=self.rng)

    def step(self, obs, actions, reward, ev, final_obs):
        """The defenders' step (reward (N,): theirs); stats when the away learner updated."""
        if not self.learns("defenders"):
            return None
        return self.agent.step(Transition(obs, actions, reward, ev.terminated, ev.timeout, final_obs))

    @staticmethod
    def reward(extrinsic: np.ndarray) -> np.ndarray:
        """zero_sum: the defenders are paid minus what the attackers' task pays them."""
        return -extrinsic

    def state_dict(self) -> dict:
        return {"agent": self.agent.state_dict(), "schedule": dict(self.state), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, s: dict) -> None:
        self.agent.load_state_dict(s["agent"])
        self.state = dict(s["schedule"])
        self.rng.bit_generator.state = s["rng"]
