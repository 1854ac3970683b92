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

Learned defenders (env.opponents: learn) get a vector of their own, `away_pieces`: the
same dm_control pieces from the away side. The other defender is the teammate, a slot with
a presence flag (a defender may play alone); the two attackers are its opponents (always
present); the landmarks are mirrored, because the away team attacks -x: its team goal is
the away goal (dm_control's observables.py swaps the halves of the landmark list for it).
Its history pieces are whether each attacker has touched the ball, and the time left.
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

# the away team's landmarks are the home team's turned half a turn: dm_control soccer gives each
# away player, under each name, the home team's feature of the mirrored name
_HALF = ["team_goal_back_right", "team_goal_mid", "team_goal_front_left", "field_front_left"]
_OTHER = ["opponent_goal_back_left", "opponent_goal_mid", "opponent_goal_front_right", "field_back_right"]
MIRROR = {**dict(zip(_HALF, _OTHER)), **dict(zip(_OTHER, _HALF))}

HISTORY = [("own_touched", 1), ("teammate_touched", 1), ("time_left", 1)]


def defender_slot(k: int) -> List[Tuple[str, int]]:
    return [(f"opponent_{k}_present", 1), (f"opponent_{k}_ego_position", 3),
            (f"opponent_{k}_ego_linear_velocity", 3)]


AWAY_TEAMMATE = [("teammate_0_present", 1), ("teammate_0_ego_position", 3), ("teammate_0_ego_linear_velocity", 3)]
ATTACKERS = [(f"opponent_{k}_{piece}", 3) for k in range(2) for piece in ("ego_position", "ego_linear_velocity")]
AWAY_HISTORY = [("attacker_0_touched", 1), ("attacker_1_touched", 1), ("time_left", 1)]


def away_pieces(history: bool = True) -> List[Tuple[str, int]]:
    return PROPRIO + BALL + AWAY_TEAMMATE + ATTACKERS + LANDMARKS + (AWAY_HISTORY if history else [])


def pieces(max_defenders: int, history: bool = True) -> List[Tuple[str, int]]:
    slots = [p for k in range(max_defenders) for p in defender_slot(k)]
    return PROPRIO + BALL + TEAMMATE + slots + LANDMARKS + (HISTORY if history else [])


def slices(max_defenders: int, history: bool = True, away: bool = False) -> Dict[str, slice]:
    """name -> slice of the observation vector (away: a learned defender's)."""
    out, start = {}, 0
    for name, size in (away_pieces(history) if away else pieces(max_defenders, history)):
        out[name] = slice(start, start + size)
        start += size
    return out


def obs_dim(max_defenders: int, history: bool = True, away: bool = False) -> int:
    return sum(size for _, size in (away_pieces(history) if away else pieces(max_defenders, history)))


def fill_history(obs: np.ndarray, touched: np.ndarray, steps: np.ndarray, max_steps: int) -> None:
    """Write the history pieces into obs (N, 2, D) in place from the episode's bookkeeping:
    touched (N, 2) so far, steps (N,) taken. The layout's last three columns."""
    obs[:, :, -3] = touched
    obs[:, :, -2] = touched[:, ::-1]
    obs[:, :, -1] = (1.0 - steps / max_steps)[:, None]


def fill_away_history(obs: np.ndarray, touched: np.ndarray, steps: np.ndarray, max_steps: int) -> None:
    """As fill_history for the defenders' obs (N, defenders, D): each attacker's touch so far."""
    obs[:, :, -3:-1] = touched[:, None, :]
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


def away_spec(history: bool = True) -> ObsSpec:
    """The learned defenders' ObsSpec: the teammate is the one slot; the first attacker's
    position and velocity are its prior (the same quantities in the same frame)."""
    sl = slices(0, history, away=True)
    cols = lambda *names: tuple(c for n in names for c in range(sl[n].start, sl[n].stop))
    fixed = cols("teammate_0_present", *(n for n, _ in AWAY_HISTORY if n in sl))
    slot = (sl["teammate_0_present"].start, cols("teammate_0_ego_position", "teammate_0_ego_linear_velocity"))
    return ObsSpec(obs_dim(0, history, away=True), fixed, (slot,),
                   cols("opponent_0_ego_position", "opponent_0_ego_linear_velocity"))


def describe(max_defenders: int = 2, history: bool = True, away: bool = False) -> str:
    """The layout as a Markdown table (README uses it; away: a learned defender's)."""
    rows = ["| slice | name |", "| --- | --- |"]
    for name, s in slices(max_defenders, history, away).items():
        rows.append(f"| {s.start}:{s.stop} | {name} |")
    return "\n".join(rows)
