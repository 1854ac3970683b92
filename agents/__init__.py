"""Learners. The paper's: REINFORCE with a state-value baseline (agents/reinforce.py)."""
from agents.reinforce import AgentConfig, Reinforce, validate_agent

__all__ = ["AgentConfig", "Reinforce", "validate_agent"]
