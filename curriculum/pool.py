"""opponent.schedule=alternate with latest_ratio < 1: each team's past policies, and which one
the frozen team plays.

Every `snapshot_every` updates of the learning team, its agent goes to <run>/pool/<team>_<k>.pt
(k counts from 1 for each team, its player id is <team>#<k>); the last `window` are kept, and
a file that left the window is deleted once a checkpoint no longer names it (so a resume always
finds its pool). At each episode's start in each environment the frozen team plays its latest
policy with probability `latest_ratio`, else one of its snapshots drawn by `opponent.sampler`
(a name, or a mapping {name: ..., option: value}):

  uniform   every snapshot alike
  pfsp      prioritized fictitious self-play: snapshot k weighs f(w_k), w_k the learning team's
            win rate over its last `games` episodes against k (0.5 before any), f = `weighting`:
            squared (1 - w)^2 (the hardest first) or variance w (1 - w) (the even ones first);
            a weight is at least `floor`, and all zero means uniform

A win: the attackers' counted goal is theirs; every other end (the ball cleared, time out)
the defenders'. A team's snapshots play only while it is frozen, so their records are the other
team's results against them. Snapshot files are written and read as checkpoints are (tensors and
plain data only, curriculum/checkpoint.py).
"""
from __future__ import annotations

import io
from collections import deque
from pathlib import Path
from typing import Callable, Dict, List

import numpy as np
import torch

from curriculum import checkpoint as checkpoints
from curriculum.run_dir import POOL, RunDirError, write_atomic
from curriculum.samplers import checked_sampler

TEAMS = ("attackers", "defenders")
WEIGHTINGS = {"squared": lambda w: (1.0 - w) ** 2, "variance": lambda w: w * (1.0 - w)}
UNSEEN = 0.5  # a snapshot's win rate before it has played


def uniform(win_rates: np.ndarray) -> np.ndarray:
    return np.full(len(win_rates), 1.0 / len(win_rates))


def pfsp(win_rates: np.ndarray, weighting: str = "squared", floor: float = 0.0) -> np.ndarray:
    """Probabilities over snapshots from the learner's win rate against each."""
    f = np.maximum(WEIGHTINGS[weighting](np.asarray(win_rates, float)), floor)
    return f / f.sum() if f.sum() > 0 else uniform(win_rates)


def _fraction(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and 0 <= v <= 1


def _whole(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 1


# name -> (function, {option: (default, check, what it must be)})
POOL_SAMPLERS: Dict[str, tuple] = {
    "uniform": (uniform, {}),
    "pfsp": (pfsp, {"weighting": ("squared", lambda v: v in WEIGHTINGS, f"one of {', '.join(WEIGHTINGS)}"),
                    "floor": (0.0, _fraction, "a number in [0, 1]"),
                    "games": (128, _whole, "a whole number >= 1")}),
}


def pool_sampler(spec) -> tuple:
    """(name, options with defaults) of opponent.sampler, checked."""
    name, given = checked_sampler(spec, "opponent", {n: opts for n, (_, opts) in POOL_SAMPLERS.items()})
    return name, {k: given.get(k, d) for k, (d, _, _) in POOL_SAMPLERS[name][1].items()}


def player_id(team: str, k: int) -> str:
    """The id of team's policy k (0: the latest, the live learner) in metrics and ratings."""
    return team if k == 0 else f"{team}#{k}"


class Pool:
    """One team's snapshots: ids in the window, their players, and the results against them."""

    def __init__(self, team: str, run_dir: Path, window: int, games: int, make_player: Callable):
        self.team, self.dir, self.window = team, Path(run_dir) / POOL, window
        self.make_player = make_player
        self.ids: List[int] = []  # in the window, oldest first
        self.taken = 0  # snapshots ever taken (the next id is taken + 1)
        self.results: Dict[int, deque] = {}  # id -> the learner's last `games` results (1: a win)
        self.games = games
        self.players: Dict[int, object] = {}

    def path(self, k: int) -> Path:
        return self.dir / f"{self.team}_{k}.pt"

    def snapshot(self, agent, layout: dict) -> int:
        """agent's state as this team's next snapshot; the oldest leaves the window."""
        self.taken += 1
        k = self.taken
        state = {"format": checkpoints.FORMAT, "team": self.team, "id": k, "layout": layout,
                 "agent": agent.policy_state()}  # a snapshot plays, never trains
        buf = io.BytesIO()
        torch.save(checkpoints.encode(state), buf)
        write_atomic(self.path(k), buf.getvalue())
        self.ids.append(k)
        self.results[k] = deque(maxlen=self.games)
        self.players[k] = self._player(state["agent"])
        while len(self.ids) > self.window:
            old = self.ids.pop(0)
            self.results.pop(old)
            self.players.pop(old)
        return k

    def _player(self, agent_state: dict):
        player = self.make_player()
        player.load_state_dict(agent_state)
        return player

    def _read(self, k: int, layout: dict) -> dict:
        path = self.path(k)
        if not path.exists():
            raise RunDirError(f"{path}: the checkpoint's pool names this snapshot and the file is gone")
        try:
            state = checkpoints.decode(torch.load(path, weights_only=True, map_location="cpu"))
        except Exception as e:  # a damaged file: torch raises several types
            raise RunDirError(f"{path}: snapshot is corrupt ({type(e).__name__})") from None
        if not isinstance(state, dict) or state.get("team") != self.team or state.get("id") != k:
            raise RunDirError(f"{path} is not {self.team}' snapshot {k}")
        if state.get("layout") != layout:
            raise RunDirError(f"{path} was written for observation layout {state.get('layout')}, "
                              f"and this run's is {layout}")
        return state

    def win_rates(self) -> np.ndarray:
        return np.array([np.mean(self.results[k]) if self.results[k] else UNSEEN for k in self.ids])

    def record(self, k: int, learner_won: bool) -> None:
        if k in self.results:  # a snapshot that left the window mid-episode is not counted
            self.results[k].append(int(learner_won))

    def prune(self) -> None:
        """Delete snapshot files outside the window (call right after a checkpoint is written)."""
        keep = {self.path(k).name for k in self.ids}
        for f in self.dir.glob(f"{self.team}_*.pt"):
            if f.name not in keep:
                f.unlink()

    def state_dict(self) -> dict:
        return {"ids": list(self.ids), "taken": self.taken,
                "results": {str(k): list(self.results[k]) for k in self.ids}}

    def load_state_dict(self, s: dict, layout: dict) -> None:
        self.ids, self.taken = list(s["ids"]), int(s["taken"])
        self.results = {k: deque(s["results"][str(k)], maxlen=self.games) for k in self.ids}
        self.players = {k: self._player(self._read(k, layout)["agent"]) for k in self.ids}
