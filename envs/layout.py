"""The per-attacker observation vector: a fixed list of named pieces.

Every piece is one of dm_control soccer's own observables for that attacker
(the composer backend reads them from the TimeStep; the batch backend computes
the same numbers from MuJoCo's arrays). Defender slots exist for
`max_defenders` defenders whatever the stage has; an absent defender's slot is
zeros with `opponent_<k>_present` = 0, so a policy trained with 0 defenders loads
unchanged with 2.

With `history` (env.history_obs) three pieces follow that no dm_control observable
holds but the reward depends on: whether this attacker and its teammate have touched
the ball this episode, and the fraction of the time limit left (1 at reset).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

PROPRIO = [
    ("body_height", 1), ("end_effectors_pos", 3), ("joints_pos", 1), ("joints_vel", 1),
    ("prev_action", 3), ("sensors_accelerometer", 3), ("sensors_gyro", 3),
    ("sensors_velocimeter", 3), ("world_zaxis", 3),
]
BALL = [("ball_ego_position", 3), ("ball_ego_linear_velocity", 3), ("ball_ego_angular_velocity", 3)]
TEAMMATE = [("teammate_0_ego_position", 3), ("teammate_0_ego_linear_velocity", 3),
            ("teammate_0_ego_orientation", 9)]
LANDMARKS = [
    ("team_goal_back_right", 2), ("team_goal_mid", 3), ("team_goal_front_left", 2),
    ("field_front_left", 2), ("opponent_goal_back_left", 2), ("opponent_goal_mid", 3),
    ("opponent_goal_front_right", 2), ("field_back_right", 2),
]

HISTORY = [("own_touched", 1), ("teammate_touched", 1), ("time_left", 1)]


def defender_slot(k: int) -> List[Tuple[str, int]]:
    return [(f"opponent_{k}_present", 1), (f"opponent_{k}_ego_position", 3),
            (f"opponent_{k}_ego_linear_velocity", 3)]


def pieces(max_defenders: int, history: bool = True) -> List[Tuple[str, int]]:
    slots = [p for k in range(max_defenders) for p in defender_slot(k)]
    return PROPRIO + BALL + TEAMMATE + slots + LANDMARKS + (HISTORY if history else [])


def slices(max_defenders: int, history: bool = True) -> Dict[str, slice]:
    """name -> slice of the observation vector."""
    out, start = {}, 0
    for name, size in pieces(max_defenders, history):
        out[name] = slice(start, start + size)
        start += size
    return out


def obs_dim(max_defenders: int, history: bool = True) -> int:
    return sum(size for _, size in pieces(max_defenders, history))


def fill_history(obs: np.ndarray, touched: np.ndarray, steps: np.ndarray, max_steps: int) -> None:
    """Write the history pieces into obs (N, 2, D) in place from the episode's bookkeeping:
    touched (N, 2) so far, steps (N,) taken. The layout's last three columns."""
    obs[:, :, -3] = touched
    obs[:, :, -2] = touched[:, ::-1]
    obs[:, :, -1] = (1.0 - steps / max_steps)[:, None]


@dataclass(frozen=True)
class ObsSpec:
    """What a normaliser needs to know about the layout: columns with a known 0..1 range
    (left as they are), and per defender slot its presence column and its other columns
    (statistics from present rows only; zero when absent)."""
    dim: int
    fixed: Tuple[int, ...]
    slots: Tuple[Tuple[int, Tuple[int, ...]], ...]
    teammate: Tuple[int, ...]  # the teammate's position and velocity columns: a slot's prior


def spec(max_defenders: int, history: bool = True) -> ObsSpec:
    sl = slices(max_defenders, history)
    cols = lambda *names: tuple(c for n in names for c in range(sl[n].start, sl[n].stop))
    fixed = cols(*[n for n in sl if n.endswith("_present")], *(n for n, _ in HISTORY if n in sl))
    slots = tuple((sl[f"opponent_{k}_present"].start,
                   cols(f"opponent_{k}_ego_position", f"opponent_{k}_ego_linear_velocity"))
                  for k in range(max_defenders))
    return ObsSpec(obs_dim(max_defenders, history), fixed, slots,
                   cols("teammate_0_ego_position", "teammate_0_ego_linear_velocity"))


def describe(max_defenders: int = 2, history: bool = True) -> str:
    """The layout as a Markdown table (README uses it)."""
    rows = ["| slice | name |", "| --- | --- |"]
    for name, s in slices(max_defenders, history).items():
        rows.append(f"| {s.start}:{s.stop} | {name} |")
    return "\n".join(rows)
