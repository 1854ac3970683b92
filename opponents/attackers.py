"""Scripted attackers: fixed attacker policies for reading learned defenders against opponents
that do not learn with them (opponent.anchors: {scripted: relay}).

Unlike the scripted defenders they act from the attackers' own observations (envs/layout.py:
the ball, the teammate and the opponent goal in each attacker's egocentric frame, the gyro,
the history pieces), so they play wherever a learned attacker would, in both backends alike.
A policy is a function registered with `@attacker` and its options, name -> (default,
(low, high)); every one has `speed` in [0, 1], scaling its roll and steer as the defenders'.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Tuple

import numpy as np

from config_error import ConfigError
from opponents.registry import read_options
from opponents.steering import KD, KP, _angle, _nearer_end, unit

DRIVE = np.array([-1.0, 0.0])  # roll = +1 moves a BoxHead away from its face, the egocentric -x


@dataclass(frozen=True)
class Attacker:
    name: str
    fn: Callable  # fn(obs (n, 2, dim), slices, **options) -> actions (n, 2, 3)
    doc: str
    options: Dict[str, Tuple[Any, Tuple[float, float]]] = field(default_factory=dict)


ATTACKERS: Dict[str, Attacker] = {}


def attacker(name: str, doc: str, **options):
    def register(fn):
        ATTACKERS[name] = Attacker(name, fn, doc, {"speed": (1.0, (0.0, 1.0)), **options})
        return fn
    return register


def _drive_at(target: np.ndarray, yaw_rate: np.ndarray):
    """(roll, steer) towards target (..., 2) in the egocentric frame, flat out: the nearer end of
    the drive axis turned to it with opponents/steering.py's PD law."""
    turn, sign = _nearer_end(_angle(np.broadcast_to(DRIVE, target.shape), target))
    return sign * np.cos(turn), -np.clip(KP * turn - KD * yaw_rate, -1.0, 1.0)


@attacker("relay", "the attacker nearer the ball runs round behind it and drives it at the goal; one that has "
          "touched it waits until its teammate has too (Env 3's success needs both)", behind=(1.0, (0.0, 3.0)))
def relay(obs, sl, speed, behind):
    ball = obs[..., sl["ball_ego_position"]][..., :2]
    goal = obs[..., sl["opponent_goal_mid"]][..., :2]
    mate = obs[..., sl["teammate_0_ego_position"]][..., :2]
    to_goal = unit(goal - ball)
    # behind the ball, nearly in line with the goal: drive through it; else to `behind` m behind it
    off_line = np.abs(ball[..., 0] * to_goal[..., 1] - ball[..., 1] * to_goal[..., 0])  # m from the ball-goal line
    lined_up = ((ball * to_goal).sum(-1) > 0) & (off_line < 0.3)
    target = np.where(lined_up[..., None], ball + to_goal, ball - behind * to_goal)
    roll, steer = _drive_at(target, obs[..., sl["sensors_gyro"]][..., 2])
    nearer = np.linalg.norm(ball, axis=-1) <= np.linalg.norm(ball - mate, axis=-1)
    if "own_touched" in sl:  # without env.history_obs: the nearer one always goes
        own = obs[..., sl["own_touched"]][..., 0] > 0.5
        theirs = obs[..., sl["teammate_touched"]][..., 0] > 0.5
        go = np.where(own != theirs, theirs, nearer)  # the one that has not touched yet goes
    else:
        go = nearer
    act = np.stack([roll * speed, steer * speed, np.zeros_like(roll)], -1)
    return np.where(go[..., None], act, 0.0)


class ScriptedAttackers:
    """A registered attacker with its options, playing both attackers as an agent's policy does."""

    def __init__(self, name: str, options: dict, slices: dict):
        self.name, self.options, self.slices = name, options, slices

    def policy(self, obs: np.ndarray, greedy: bool = True, rng=None) -> np.ndarray:
        return ATTACKERS[self.name].fn(obs, self.slices, **self.options)


def scripted_attackers(entry, slices: dict, where: str) -> Tuple[str, ScriptedAttackers]:
    """(label, policy) for `relay` or {name: relay, speed: 0.5, ...}; ConfigError names what is wrong."""
    given = dict(entry.items()) if hasattr(entry, "items") else {"name": entry}
    name = given.pop("name", None)
    if not isinstance(name, str) or name not in ATTACKERS:
        raise ConfigError(f"{where}={name!r}: unknown scripted attacker; registered: {', '.join(ATTACKERS)}")
    values = read_options(ATTACKERS[name].options, given, where, f"scripted attacker {name!r}")
    label = name if values["speed"] == 1.0 else f"{name}@{values['speed']:g}"
    return label, ScriptedAttackers(name, values, slices)
