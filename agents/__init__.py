"""Learners behind one seam (agents/base.py), found by name: `agent=reinforce` (the
paper's REINFORCE with a baseline) or `agent=ppo` (PPO / MAPPO)."""
from agents.base import AGENTS, Agent, Transition, agent_config, make_agent, register
from agents import ppo, reinforce  # noqa: F401  (importing registers them)

__all__ = ["AGENTS", "Agent", "Transition", "agent_config", "make_agent", "register"]
