"""Reference backend: N dm_control composer environments stepped one after another."""
from __future__ import annotations

import re
from dataclasses import fields

import numpy as np
from dm_control import composer, mjcf
from dm_control.locomotion.soccer import team as team_lib

from envs import layout
from envs.config import EnvConfig
from envs.events import Events, combine, distances
from envs.scene import ScenarioTask, goal_mouth
from opponents import Scene, Team


def _observation(obs_dict: dict, cfg: EnvConfig, defenders: int) -> np.ndarray:
    """One attacker's vector; defenders at index `defenders` and beyond are absent this episode."""
    parts = []
    for name, size in layout.pieces(cfg.max_defenders, cfg.history_obs):
        slot = re.match(r"opponent_(\d+)_", name)
        k = int(slot.group(1)) if slot else -1  # a defender's slot, or not one
        if name.endswith("_present"):
            parts.append(np.array([1.0 if k < defenders else 0.0]))
        elif name in obs_dict and k < defenders:
            parts.append(np.asarray(obs_dict[name], np.float64).reshape(-1))
        else:  # an absent defender's slot, or a history piece (filled by the scenario)
            parts.append(np.zeros(size))
    return np.concatenate(parts)


def _away_observation(obs_dict: dict, cfg: EnvConfig, defenders: int) -> np.ndarray:
    """One learned defender's vector (envs/layout.py, away_pieces) from its TimeStep
    observables (dm_control mirrors the landmarks for the away team); the teammate absent with one defender."""
    parts = []
    for name, size in layout.away_pieces(cfg.history_obs):
        if name == "teammate_0_present":
            parts.append(np.array([1.0 if defenders > 1 else 0.0]))
        elif name.startswith("teammate_0_") and defenders < 2:
            parts.append(np.zeros(size))
        elif name in obs_dict:
            parts.append(np.asarray(obs_dict[name], np.float64).reshape(-1))
        else:  # a history piece (filled by the scenario)
            parts.append(np.zeros(size))
    return np.concatenate(parts)


class ComposerScenario:
    """One scenario on composer, with the episode bookkeeping of envs.events. `tasks`: the
    scenarios its episodes may play (cfg is the compiled one); reset(k) starts one of task k."""

    def __init__(self, cfg: EnvConfig, seed: int, tasks=None):
        self.cfg = cfg
        self.tasks, self.task_index = tasks or [cfg], 0
        self.task = ScenarioTask(cfg, np.random.default_rng(seed))
        self.env = composer.Environment(self.task, time_limit=float("inf"), random_state=seed,
                                        strip_singleton_obs_buffer_dim=True,
                                        recompile_mjcf_every_episode=False)
        self._idle = [np.zeros(3) for _ in self.task.defenders]  # motionless defenders
        self.team = Team(self.tasks, [seed], cfg.defenders)
        self.own_goal = goal_mouth(self.task.arena)
        self.goal_mid = np.asarray(self.task.arena.away_goal.mid[:2], float)
        self.steps, self.touched = 0, np.zeros(2, bool)

    @property
    def physics(self):
        return self.env.physics

    def reset(self, task: int = 0) -> np.ndarray:
        self.task_index = task
        self.task.episode_cfg = self.tasks[task]
        self._ts = self.env.reset()
        self.steps = 0
        self.touched = np.zeros(2, bool)
        return self.observe()

    def observe(self) -> np.ndarray:
        """(2, D): the last TimeStep's observables, with the history pieces of now."""
        defenders = self.tasks[self.task_index].defenders
        obs = np.stack([_observation(self._ts.observation[i], self.cfg, defenders) for i in range(2)])
        if self.cfg.history_obs:
            layout.fill_history(obs[None], self.touched[None], np.array([self.steps]), self.cfg.max_steps)
        return obs

    def observe_away(self) -> np.ndarray:
        """(defenders, D'): the learned defenders' observations now (players 2.. of the TimeStep)."""
        defenders = self.tasks[self.task_index].defenders
        obs = np.stack([_away_observation(self._ts.observation[2 + k], self.cfg, defenders)
                        for k in range(self.cfg.defenders)])
        if self.cfg.history_obs:
            layout.fill_away_history(obs[None], self.touched[None], np.array([self.steps]), self.cfg.max_steps)
        return obs

    def scene(self) -> Scene:
        """The defenders' view of the physics now, as the batch backend builds it (n = 1)."""
        ph, task = self.physics, self.task
        ball_joint = mjcf.get_attachment_frame(task.ball.mjcf_model).freejoint
        roots = [ph.bind(w.root_body) for w in task.defenders]
        steer = [ph.bind(w.mjcf_model.find("joint", "steer")).qvel[0] for w in task.defenders]
        vel = [np.zeros(2) if w.pinned else ph.bind(w._root_joints[:2]).qvel for w in task.defenders]
        return Scene.from_arrays(ph.bind(task.ball.geom).xpos[None, :2].copy(), ph.bind(ball_joint).qvel[None, :2].copy(),
                                 np.array([[r.xpos for r in roots]]).reshape(1, -1, 3),
                                 np.array([[r.xmat for r in roots]]).reshape(1, -1, 9),
                                 np.array([vel], float).reshape(1, -1, 2), np.array([steer]).reshape(1, -1),
                                 np.stack([ph.bind(w.root_body).xpos[:2] for w in task.attackers])[None], self.own_goal)

    def step_events(self, actions: np.ndarray, away: np.ndarray = None):
        """actions (2, 3) in [-1, 1] -> obs (2, D) at the step's end, before any reset, and
        the step's Events (arrays over N = 1). away (defenders, 3): learned defenders' actions."""
        defenders = self._idle
        if self.team.moves:
            defenders = list(self.team.act(self.scene(), np.array([self.task_index]),
                                           None if away is None else np.asarray(away)[None])[0])
        self._ts = self.env.step(list(np.clip(actions, -1.0, 1.0)) + defenders)
        self.steps += 1
        scorer = self.task.arena.detected_goal()
        touched_before = self.touched[None].copy()
        events = combine(self.cfg, self.task.touch[None].copy(), touched_before,
                         np.array([scorer == team_lib.Team.HOME]), np.array([scorer == team_lib.Team.AWAY]),
                         np.array([bool(self.task.arena.detected_off_court())]), np.array([self.steps]),
                         distances(*(p[None] for p in self.task.positions_before),
                                   *(p[None] for p in self.task.positions(self.physics)), self.goal_mid),
                         task=[self.task_index])
        self.touched = events.touched[0].copy()
        return self.observe(), events


class ComposerVecEnv:
    """N independent scenarios; an environment whose episode ends is reset at once and
    its returned observation is the first of the new episode (final_obs keeps the last)."""

    num_attackers = 2

    def __init__(self, cfg: EnvConfig, num_envs: int, seed: int, tasks=None):
        self.cfg = cfg
        self.num_envs = num_envs
        seeds = np.random.SeedSequence(seed).generate_state(num_envs)
        self.envs = [ComposerScenario(cfg, int(s), tasks) for s in seeds]
        self.obs_dim = layout.obs_dim(cfg.max_defenders, cfg.history_obs)
        self.draw_tasks = lambda ids: np.zeros(len(ids), int)  # the caller's sampler replaces it
        self.learned = self.envs[0].team.learned
        self.away_obs = self.away_final_obs = None  # as BatchVecEnv's

    def reset(self) -> np.ndarray:
        tasks = self.draw_tasks(np.arange(self.num_envs))
        obs = np.stack([e.reset(int(t)) for e, t in zip(self.envs, tasks)])
        if self.learned:
            self.away_obs = np.stack([e.observe_away() for e in self.envs])
        return obs

    def stagger(self, steps: np.ndarray) -> np.ndarray:
        """As BatchVecEnv.stagger."""
        for e, k in zip(self.envs, steps):
            e.steps = int(k)
        if self.learned:
            self.away_obs = np.stack([e.observe_away() for e in self.envs])
        return np.stack([e.observe() for e in self.envs])

    def step(self, actions: np.ndarray, away: np.ndarray = None):
        """actions (N, 2, 3) -> obs (N, 2, D), Events over N, final_obs (N, 2, D); away as BatchVecEnv's."""
        obs, evs = zip(*(e.step_events(a, None if away is None else away[i])
                         for i, (e, a) in enumerate(zip(self.envs, actions))))
        events = Events(**{f.name: np.concatenate([getattr(ev, f.name) for ev in evs]) for f in fields(Events)})
        final_obs = np.stack(obs)
        obs = final_obs.copy()
        if self.learned:
            self.away_final_obs = np.stack([e.observe_away() for e in self.envs])
            self.away_obs = self.away_final_obs.copy()
        done = np.flatnonzero(events.done)
        for i, task in zip(done, self.draw_tasks(done)):
            obs[i] = self.envs[i].reset(int(task))
            if self.learned:
                self.away_obs[i] = self.envs[i].observe_away()
        return obs, events, final_obs

    def close(self) -> None:
        for e in self.envs:
            e.env.close()
