"""Start positions sampled from the configured regions.

Pure numpy on a per-environment Generator, so both simulation backends draw the
same numbers in the same order and start every episode identically.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.config import EnvConfig, Region

_MAX_TRIES = 200


@dataclass
class StartState:
    attackers: np.ndarray  # (2, 3): x, y, heading
    defenders: np.ndarray  # (defenders, 3)
    ball: np.ndarray  # (2,): x, y


def _draw(rng: np.random.Generator, region: Region) -> np.ndarray:
    return np.array([rng.uniform(*region.x), rng.uniform(*region.y),
                     rng.uniform(*region.heading)])


def _far_enough(pos: np.ndarray, others, min_sep: float) -> bool:
    return all(np.hypot(*(pos[:2] - o[:2])) >= min_sep for o in others)


def sample_start(rng: np.random.Generator, cfg: EnvConfig, num_attackers: int = 2) -> StartState:
    """Attackers, then defenders, each redrawn until min_separation from those before;
    then the ball (at attacker 0's feet or from its region)."""
    placed = []
    second = cfg.start.second_attacker or cfg.start.attackers
    regions = [cfg.start.attackers] + [second] * (num_attackers - 1) + [cfg.start.defenders] * cfg.defenders
    for region in regions:
        for _ in range(_MAX_TRIES):
            pos = _draw(rng, region)
            if _far_enough(pos, placed, cfg.start.min_separation):
                break
        placed.append(pos)  # after _MAX_TRIES the last draw stands: regions may be tight
    attackers = np.array(placed[:num_attackers])
    defenders = np.array(placed[num_attackers:]).reshape(-1, 3)
    if cfg.start.ball_at_attacker:
        x, y, heading = attackers[0]
        ball = np.array([x, y]) + cfg.start.ball_offset * np.array([np.cos(heading), np.sin(heading)])
    else:
        ball = _draw(rng, cfg.start.ball)[:2]
    return StartState(attackers, defenders, ball)


def steer_angle(heading: float) -> float:
    """BoxHead faces its body +x; at steer=0 that is world -y, and steer turns about -z."""
    return -np.pi / 2 - heading
