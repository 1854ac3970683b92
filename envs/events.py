"""Per-step events: the seam between scenarios and reward terms.

Backends measure the raw facts (who touched the ball in this control step, which
goal detector fired, whether the ball left the field); `combine` turns them into
the full event set with the same rules for every backend.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from envs.config import EnvConfig

# Names a reward term may ask for (rewards/ checks against this list).
EVENT_NAMES = ("touch", "first_touch_by", "touched", "goal", "own_goal", "ball_out",
               "timeout", "terminated", "success", "done")


@dataclass
class Events:
    """Arrays over N environments; (N, attackers) for the per-attacker ones."""
    touch: np.ndarray  # touched the ball in this control step (any substep)
    first_touch_by: np.ndarray  # touched for the first time this episode, in this step
    touched: np.ndarray  # touched at least once this episode, up to and including this step
    goal: np.ndarray  # the attackers scored (ball centre in the defenders' goal)
    own_goal: np.ndarray  # the ball went into the attackers' own goal
    ball_out: np.ndarray  # ball centre outside the field at the end of the step
    timeout: np.ndarray  # the episode reached max_steps without ending otherwise (truncation)
    terminated: np.ndarray  # the episode ended by a rule of the task (goal, own goal, ball out with end)
    success: np.ndarray  # the scenario's success rule held at this step
    done: np.ndarray  # the episode ended at this step (env auto-resets)

    def row(self, i: int) -> dict:
        return {f.name: getattr(self, f.name)[i].copy() for f in fields(self)}


def combine(cfg: EnvConfig, touch, touched_before, goal, own_goal, ball_out, steps) -> Events:
    """Apply the success, ball-out and time-limit rules. `steps` counts control steps
    taken in the episode including this one."""
    touch = np.asarray(touch, bool)
    touched = touched_before | touch
    if cfg.success == "goal":
        success = goal.copy()
    else:  # goal_after_all_touched: every attacker touched the ball by the goal's step
        success = goal & touched.all(axis=1)
    ended = goal | own_goal
    if cfg.ball_out == "end":
        ended = ended | ball_out
    timeout = ~ended & (steps >= cfg.max_steps)
    return Events(touch=touch, first_touch_by=touch & ~touched_before, touched=touched,
                  goal=goal, own_goal=own_goal, ball_out=ball_out, timeout=timeout,
                  terminated=ended, success=success, done=ended | timeout)
