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
               "timeout", "terminated", "success", "done", "steps",
               "ball_goal_distance", "ball_goal_distance_before", "ball_distance", "ball_distance_before")
# the continuous quantities, measured by the backends (metres, on the pitch's plane): the
# ball's centre to the opponents' goal mouth centre; each attacker's root to the ball. "before"
# is at the start of the step (after any throw-in), the other at its end (before a reset).
DISTANCES = ("ball_goal_distance", "ball_goal_distance_before", "ball_distance", "ball_distance_before")


@dataclass
class Events:
    """Arrays over N environments; (N, attackers) for the per-attacker ones."""
    touch: np.ndarray  # touched the ball in this control step (any substep)
    first_touch_by: np.ndarray  # touched for the first time this episode, in this step
    touched: np.ndarray  # touched at least once this episode, up to and including this step
    goal: np.ndarray  # the attackers scored (ball centre in the defenders' goal)
    own_goal: np.ndarray  # the ball went into the attackers' own goal
    ball_out: np.ndarray  # ball centre outside the field at the end of the step, and not in a goal
    timeout: np.ndarray  # the episode reached max_steps without ending otherwise (truncation)
    terminated: np.ndarray  # the episode ended by a rule of the task (goal, own goal, ball out with end)
    success: np.ndarray  # the scenario's success rule held at this step
    done: np.ndarray  # the episode ended at this step (env auto-resets)
    steps: np.ndarray  # control steps of the episode, this one included
    ball_goal_distance: np.ndarray
    ball_goal_distance_before: np.ndarray
    ball_distance: np.ndarray  # (N, attackers)
    ball_distance_before: np.ndarray  # (N, attackers)
    task: np.ndarray  # index of the task the step's episode plays (a stage's task list; 0 for one task)

    def row(self, i: int) -> dict:
        return {f.name: getattr(self, f.name)[i].copy() for f in fields(self)}


def combine(cfg: EnvConfig, touch, touched_before, goal, own_goal, ball_out, steps, distances=None,
            task=None) -> Events:
    """Apply the success, ball-out and time-limit rules. `steps` counts control steps
    taken in the episode including this one; `distances` maps DISTANCES to arrays (both
    backends measure them; None gives zeros, for scripted tests of the discrete rules)."""
    touch = np.asarray(touch, bool)
    if distances is None:
        n = len(touch)
        distances = {k: np.zeros((n, 2) if k.startswith("ball_distance") else n) for k in DISTANCES}
    # the field detector ends at the goal line, so a ball in a goal is also off the field
    ball_out = ball_out & ~goal & ~own_goal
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
                  terminated=ended, success=success, done=ended | timeout, steps=np.asarray(steps).copy(),
                  task=np.zeros(len(touch), int) if task is None else np.asarray(task, int).copy(),
                  **{k: np.asarray(distances[k], float) for k in DISTANCES})


def distances(ball_before, attackers_before, ball_after, attackers_after, goal_mid) -> dict:
    """DISTANCES from xy positions: ball (N, 2), attackers (N, 2 attackers, 2), goal_mid (2,)."""
    to_ball = lambda a, b: np.linalg.norm(a - b[:, None], axis=-1)
    return {"ball_goal_distance": np.linalg.norm(ball_after - goal_mid, axis=-1),
            "ball_goal_distance_before": np.linalg.norm(ball_before - goal_mid, axis=-1),
            "ball_distance": to_ball(attackers_after, ball_after),
            "ball_distance_before": to_ball(attackers_before, ball_before)}
