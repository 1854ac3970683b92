"""Per-episode scores of how much the learner can still learn from a task, for samplers that
rank tasks by them (curriculum=plr): the positive value loss of Jiang et al. 2021, the mean over
an episode's steps of max(A_t, 0), A_t its generalised advantage estimate from the learner's own
values (gamma, lambda). Kept per environment through the episode, and checkpointed with it.
"""
from __future__ import annotations

import numpy as np


def positive_value_loss(rewards, values, last_value: float, gamma: float, lam: float) -> float:
    """mean_t max(A_t, 0), A_t = sum_k (gamma lam)^k delta_{t+k}, delta_t = r_t + gamma V_{t+1} - V_t;
    V after the last step is last_value (0 when the episode ended by the task's rule)."""
    adv, total, next_v = 0.0, 0.0, float(last_value)
    for t in range(len(rewards) - 1, -1, -1):
        adv = rewards[t] + gamma * next_v - values[t] + gamma * lam * adv
        total += max(adv, 0.0)
        next_v = values[t]
    return total / max(len(rewards), 1)


class EpisodeScores:
    """Each environment's running episode: the learner's value before each step and the step's reward."""

    def __init__(self, num_envs: int, max_steps: int, gamma: float, lam: float):
        self.gamma, self.lam = gamma, lam
        self.values = np.zeros((max_steps + 1, num_envs))
        self.rewards = np.zeros((max_steps + 1, num_envs))

    def record(self, step: np.ndarray, values: np.ndarray, rewards: np.ndarray) -> None:
        """step (N,): each environment's step index within its episode (0 at its first step)."""
        envs = np.arange(len(step))
        self.values[step, envs], self.rewards[step, envs] = values, rewards

    def finish(self, i: int, length: int, last_value: float) -> float:
        return positive_value_loss(self.rewards[:length, i], self.values[:length, i], last_value,
                                   self.gamma, self.lam)

    def state_dict(self) -> dict:
        return {"values": self.values.copy(), "rewards": self.rewards.copy()}

    def load_state_dict(self, state: dict) -> None:
        self.values, self.rewards = np.array(state["values"]), np.array(state["rewards"])
