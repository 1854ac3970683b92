"""The per-attacker observation vector: a fixed list of named pieces.

Every piece is one of dm_control soccer's own observables for that attacker
(the composer backend reads them from the TimeStep; the batch backend computes
the same numbers from MuJoCo's arrays). Defender slots exist for
`max_defenders` defenders whatever the stage has; an absent defender's slot is
zeros with `opponent_<k>_present` = 0, so a policy trained with 0 defenders loads
unchanged with 2.
"""
from __future__ import annotations

from typing import Dict, List, Tuple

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


def defender_slot(k: int) -> List[Tuple[str, int]]:
    return [(f"opponent_{k}_present", 1), (f"opponent_{k}_ego_position", 3),
            (f"opponent_{k}_ego_linear_velocity", 3)]


def pieces(max_defenders: int) -> List[Tuple[str, int]]:
    slots = [p for k in range(max_defenders) for p in defender_slot(k)]
    return PROPRIO + BALL + TEAMMATE + slots + LANDMARKS


def slices(max_defenders: int) -> Dict[str, slice]:
    """name -> slice of the observation vector."""
    out, start = {}, 0
    for name, size in pieces(max_defenders):
        out[name] = slice(start, start + size)
        start += size
    return out


def obs_dim(max_defenders: int) -> int:
    return sum(size for _, size in pieces(max_defenders))


def describe(max_defenders: int = 2) -> str:
    """The layout as a Markdown table (README uses it)."""
    rows = ["| slice | name |", "| --- | --- |"]
    for name, s in slices(max_defenders).items():
        rows.append(f"| {s.start}:{s.stop} | {name} |")
    return "\n".join(rows)
