"""Reference backend: N dm_control composer environments stepped one after another."""
from __future__ import annotations

import numpy as np
from dm_control import composer
from dm_control.locomotion.soccer import team as team_lib

from envs import layout
from envs.config import EnvConfig
from envs.events import Events, combine
from envs.scene import ScenarioTask


def _observation(obs_dict: dict, cfg: EnvConfig) -> np.ndarray:
    parts = []
    for name, size in layout.pieces(cfg.max_defenders):
        if name.endswith("_present"):
            k = int(name.split("_")[1])
            parts.append(np.array([1.0 if k < cfg.defenders else 0.0]))
        elif name in obs_dict:
            parts.append(np.asarray(obs_dict[name], np.float64).reshape(-1))
        else:  # an absent defender's slot
            parts.append(np.zeros(size))
    return np.concatenate(parts)


class ComposerScenario:
    """One scenario on composer, with the episode bookkeeping of envs.events."""

    def __init__(self, cfg: EnvConfig, seed: int):
        self.cfg = cfg
        self.task = ScenarioTask(cfg, np.random.default_rng(seed))
        self.env = composer.Environment(self.task, time_limit=float("inf"), random_state=seed,
                                        strip_singleton_obs_buffer_dim=True,
                                        recompile_mjcf_every_episode=False)
        self._idle = [np.zeros(3) for _ in self.task.defenders]  # motionless defenders

    @property
    def physics(self):
        return self.env.physics

    def reset(self) -> np.ndarray:
        ts = self.env.reset()
        self.steps = 0
        self.touched = np.zeros(2, bool)
        return self._obs(ts)

    def _obs(self, ts) -> np.ndarray:
        return np.stack([_observation(ts.observation[i], self.cfg) for i in range(2)])

    def step(self, actions: np.ndarray):
        """actions (2, 3) in [-1, 1]. Returns obs (2, D) and the raw per-step facts."""
        ts = self.env.step(list(np.clip(actions, -1.0, 1.0)) + self._idle)
        self.steps += 1
        scorer = self.task.arena.detected_goal()
        raw = dict(touch=self.task.touch.copy(),
                   goal=scorer == team_lib.Team.HOME,
                   own_goal=scorer == team_lib.Team.AWAY,
                   ball_out=bool(self.task.arena.detected_off_court()))
        return self._obs(ts), raw

    def step_events(self, actions: np.ndarray):
        """One environment's step with its full Events (arrays over N = 1), for users of a
        single scenario (envs/pettingzoo.py, replay.py); ComposerVecEnv combines N at once."""
        touched_before = self.touched[None].copy()
        obs, raw = self.step(actions)
        events = combine(self.cfg, raw["touch"][None], touched_before, np.array([raw["goal"]]),
                         np.array([raw["own_goal"]]), np.array([raw["ball_out"]]), np.array([self.steps]))
        self.touched = events.touched[0].copy()
        return obs, events


class ComposerVecEnv:
    """N independent scenarios; an environment whose episode ends is reset at once and
    its returned observation is the first of the new episode (final_obs keeps the last)."""

    num_attackers = 2

    def __init__(self, cfg: EnvConfig, num_envs: int, seed: int):
        self.cfg = cfg
        self.num_envs = num_envs
        seeds = np.random.SeedSequence(seed).generate_state(num_envs)
        self.envs = [ComposerScenario(cfg, int(s)) for s in seeds]
        self.obs_dim = layout.obs_dim(cfg.max_defenders)

    def reset(self) -> np.ndarray:
        return np.stack([e.reset() for e in self.envs])

    def step(self, actions: np.ndarray):
        """actions (N, 2, 3) -> obs (N, 2, D), Events over N, final_obs (N, 2, D)."""
        obs, raws = zip(*(e.step(a) for e, a in zip(self.envs, actions)))
        obs = np.stack(obs)
        stack = lambda key: np.array([r[key] for r in raws])
        touched_before = np.stack([e.touched for e in self.envs])
        steps = np.array([e.steps for e in self.envs])
        events = combine(self.cfg, stack("touch"), touched_before, stack("goal"),
                         stack("own_goal"), stack("ball_out"), steps)
        final_obs = obs.copy()
        for i, env in enumerate(self.envs):
            env.touched = events.touched[i].copy()
            if events.done[i]:
                obs[i] = env.reset()
        return obs, events, final_obs

    def close(self) -> None:
        for e in self.envs:
            e.env.close()
