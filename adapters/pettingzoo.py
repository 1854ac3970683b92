"""stepwise's scenarios as a PettingZoo ParallelEnv, for MARL libraries that speak it.

    from adapters.pettingzoo import parallel_env
    env = parallel_env(env="env3", defenders=1, reward="shaped")
    obs, infos = env.reset(seed=0)
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step(
            {a: env.action_space(a).sample() for a in env.agents})

One agent per attacker ("attacker_0", "attacker_1"), observations the 77-number layout
of envs/layout.py (float32), actions in [-1, 1]^3. Both receive the team reward of the
chosen preset (conf/reward/). The defenders play the preset's `opponents` (env4: a keeper
and a chaser; `opponents="chase"` overrides it), scripted from the physics. With
`opponents="learn"` they are agents too ("defender_0", ...): each observes the 70-number away
layout (envs/layout.py, away_pieces: mirrored, the other defender as its teammate) and receives
the zero-sum reward, minus the attackers' extrinsic reward. An episode *terminates* on a goal,
an own goal or (with ball_out=end) the ball leaving the field, and is *truncated* at the time
limit. It runs on the composer backend (the reference), one environment.
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from gymnasium import spaces
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException
from pettingzoo import ParallelEnv

from envs import layout
from envs.composer_backend import ComposerScenario
from config_error import ConfigError
from envs.config import EnvConfig, validate_env
from rewards import Reward, RewardConfig

CONF = Path(__file__).resolve().parents[1] / "conf"


def _load(group: str, name: str):
    """conf/<group>/<name>.yaml with the presets its Hydra `defaults` list names merged under it."""
    path = CONF / group / f"{name}.yaml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in (CONF / group).glob("*.yaml")))
        raise ConfigError(f"{group}={name!r}: no such preset; known: {known}")
    node = OmegaConf.load(path)
    parents = [d for d in node.pop("defaults", []) if d != "_self_"]  # env4: defaults [env3, _self_]
    return OmegaConf.merge(*(_load(group, p) for p in parents), node)


def _preset(group: str, name: str, schema, overrides=None):
    """conf/<group>/<name>.yaml with `overrides` (nested dicts), typed by `schema`."""
    base = OmegaConf.merge(OmegaConf.structured(schema), _load(group, name))
    for key in overrides or {}:
        if key not in base:
            raise ConfigError(f"{group}.{key}: the scenario has no option {key!r}; it has: {', '.join(base)}")
    try:
        return OmegaConf.to_object(OmegaConf.merge(base, overrides or {}))
    except OmegaConfBaseException as e:
        raise ConfigError(f"{group}.{getattr(e, 'full_key', '?')}: {str(e).splitlines()[0]}") from None


class SoccerParallelEnv(ParallelEnv):
    metadata = {"name": "stepwise_soccer_v0", "render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(self, env: str = "env3", defenders: int = None, reward: str = "shaped",
                 render_mode: str = None, **overrides):
        if defenders is not None:
            overrides["defenders"] = defenders
        self.cfg = validate_env(_preset("env", env, EnvConfig, overrides))
        self.reward = Reward(_preset("reward", reward, RewardConfig))
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ConfigError(f"render_mode={render_mode!r}: allowed None, rgb_array")
        self.render_mode = render_mode
        self.agents = []
        self.scenario = ComposerScenario(self.cfg, 0)
        if any(s.name == "saved" for slots in self.scenario.team.slots for s in slots):
            raise ConfigError("opponents 'saved' is a run's checkpoint that run.py plays; here give 'learn' "
                              "and play the defenders as agents")
        self.learned = self.scenario.team.learned  # opponents="learn": the defenders are agents
        self.defenders = [f"defender_{k}" for k in range(self.cfg.defenders)] if self.learned else []
        self.possible_agents = [f"attacker_{i}" for i in range(2)] + self.defenders

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        if agent in self.defenders:
            return spaces.Box(-np.inf, np.inf, (layout.obs_dim(0, self.cfg.history_obs, away=True),), np.float32)
        dim = layout.obs_dim(self.cfg.max_defenders, self.cfg.history_obs)
        return spaces.Box(-np.inf, np.inf, (dim,), np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return spaces.Box(-1.0, 1.0, (3,), np.float32)

    def _obs(self, obs: np.ndarray) -> dict:
        out = {f"attacker_{i}": obs[i].astype(np.float32) for i in range(2)}
        if self.learned:
            away = self.scenario.observe_away()
            out.update({a: away[k].astype(np.float32) for k, a in enumerate(self.defenders)})
        return out

    def reset(self, seed=None, options=None):
        if seed is not None:  # start positions come from the task's Generator, physics noise from composer's
            self.scenario.task.rng = np.random.default_rng(seed)
            self.scenario.env.random_state.seed(seed)
            self.scenario.team.reseed([seed])  # the scripted defenders' action noise
        self.agents = list(self.possible_agents)
        obs = self.scenario.reset()
        return self._obs(obs), {a: {} for a in self.agents}

    def step(self, actions):
        act = lambda names: np.stack([np.asarray(actions.get(a, np.zeros(3)), np.float64) for a in names])
        obs, ev = self.scenario.step_events(act([f"attacker_{i}" for i in range(2)]),
                                            act(self.defenders) if self.learned else None)
        per_term = self.reward(ev)
        reward = float(per_term.sum(1)[0])
        away = -float(self.reward.split(per_term)[0][0])  # zero-sum: minus the attackers' extrinsic reward
        info = {"success": bool(ev.success[0]), "touched": ev.touched[0].tolist(), "goal": bool(ev.goal[0])}
        agents = self.agents
        out = (self._obs(obs), {a: away if a in self.defenders else reward for a in agents},
               {a: bool(ev.terminated[0]) for a in agents},
               {a: bool(ev.timeout[0]) for a in agents}, {a: dict(info) for a in agents})
        if ev.done[0]:
            self.agents = []
        return out

    def render(self):
        if self.render_mode is None:
            return None
        return self.scenario.physics.render(height=240, width=320, camera_id=-1)

    def close(self):
        self.scenario.env.close()


def parallel_env(env: str = "env3", defenders: int = None, reward: str = "shaped", render_mode: str = None,
                 **overrides) -> SoccerParallelEnv:
    """A scenario preset (conf/env/<env>.yaml) with `defenders` and any env option overridden."""
    return SoccerParallelEnv(env=env, defenders=defenders, reward=reward, render_mode=render_mode, **overrides)
