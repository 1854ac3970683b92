"""The defenders of a batch of environments: each environment's task names a Slot per defender;
`act` gives every defender's action for one control step."""
from __future__ import annotations

import numpy as np

from opponents.registry import OPPONENTS, resolve

NOISE_STREAM = 0x6F70  # a stream of its own beside the start positions' (seeded per environment)


class Team:
    def __init__(self, tasks, seeds, defenders: int):
        """tasks: the EnvConfigs environments may play (indexed by Events.task); seeds: one per
        environment; defenders: the compiled model's defender count."""
        self.defenders = defenders
        self.slots = [resolve(t.opponents, t.opponent_speed, t.defenders, t.max_defenders) for t in tasks]
        self.moves = any(s.moves for slots in self.slots for s in slots)
        self.learned = any(s.learned for slots in self.slots for s in slots)
        self.noisy = [any(s.opts["noise"] > 0 for s in slots) for slots in self.slots]
        self.reseed(seeds)

    def reseed(self, seeds) -> None:
        self.rngs = [np.random.default_rng([int(s), NOISE_STREAM]) for s in seeds]

    def act(self, scene, task: np.ndarray, away: np.ndarray = None) -> np.ndarray:
        """(n, defenders, 3) actions for scene (n environments) where environment i plays task[i];
        a learned slot (opponent `learn`) plays its column of away (n, defenders, 3)."""
        n = len(task)
        out = np.zeros((n, self.defenders, 3))
        for k in np.unique(task):
            rows = np.flatnonzero(task == k)
            sub = scene if len(rows) == n else scene.take(rows)
            for d, slot in enumerate(self.slots[k]):
                if not slot.moves:
                    continue
                if slot.learned:
                    if away is None:
                        raise ValueError(f"defender {d} is learned (opponent 'learn'): step() needs its actions")
                    out[rows, d] = away[rows, d]
                    continue
                opts = slot.opts
                speed, noise = opts.pop("speed"), opts.pop("noise")
                roll, steer, kick = OPPONENTS[slot.name].fn(sub, d, **opts)
                a = np.stack([roll, steer, kick], -1)
                if noise > 0:
                    a[:, :2] += noise * np.stack([self.rngs[i].standard_normal(2) for i in rows])
                a[:, :2] = speed * np.clip(a[:, :2], -1.0, 1.0)
                out[rows, d] = a
        return np.clip(out, -1.0, 1.0)

    def state_dict(self) -> list:
        return [r.bit_generator.state for r in self.rngs]

    def load_state_dict(self, states) -> None:
        for r, s in zip(self.rngs, states or []):
            r.bit_generator.state = s
