"""Elo ratings of the players in a self-play run (opponent=learn): both learners ("attackers",
"defenders") and every snapshot in the pools ("attackers#3").

Each training episode with learned defenders is one game between the attacker player and the
defender player that played it: the attackers win with a counted goal, the defenders with
every other end (the ball cleared, time out). With E = 1 / (1 + 10^((R_d - R_a) / 400)) the
attackers' expected score and S their score (1 or 0), R_a += K (S - E) and R_d -= K (S - E):
what one side gains the other loses. A snapshot starts at its learner's rating when taken.
Elo is relative to the players it has met, so it drifts with them (ML-Agents issue #3752);
read it beside the fixed panel (eval.opponents), whose opponents do not move.
"""
from __future__ import annotations

from typing import Dict, List


class Elo:
    def __init__(self, k: float = 16.0, initial: float = 1200.0):
        self.k, self.initial = float(k), float(initial)
        self.ratings: Dict[str, float] = {}
        self.games: Dict[str, int] = {}

    def rating(self, player: str) -> float:
        return self.ratings.get(player, self.initial)

    def expected(self, attacker: str, defender: str) -> float:
        """The attackers' expected score against the defenders."""
        return 1.0 / (1.0 + 10.0 ** ((self.rating(defender) - self.rating(attacker)) / 400.0))

    def game(self, attacker: str, defender: str, attackers_won: bool) -> float:
        """One game's result; the attackers' change (the defenders' is minus it)."""
        delta = self.k * (float(attackers_won) - self.expected(attacker, defender))
        self.ratings[attacker] = self.rating(attacker) + delta
        self.ratings[defender] = self.rating(defender) - delta
        for p in (attacker, defender):
            self.games[p] = self.games.get(p, 0) + 1
        return delta

    def copy(self, source: str, player: str) -> None:
        """A new player (a snapshot) at source's rating, with no games of its own."""
        self.ratings[player], self.games[player] = self.rating(source), 0

    def drop(self, player: str) -> None:
        """A snapshot that left the pool: its last rating stays in ratings.csv's earlier rows."""
        self.ratings.pop(player, None)
        self.games.pop(player, None)

    def rows(self, episode: int) -> List[dict]:
        """ratings.csv rows: every rated player now, by name."""
        return [{"episode": episode, "player": p, "rating": round(self.ratings[p], 3), "games": self.games.get(p, 0)}
                for p in sorted(self.ratings)]

    def state_dict(self) -> dict:
        return {"ratings": dict(self.ratings), "games": dict(self.games)}

    def load_state_dict(self, s: dict) -> None:
        self.ratings, self.games = dict(s["ratings"]), dict(s["games"])
