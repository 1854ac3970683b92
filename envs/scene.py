"""The soccer scenario as a dm_control composer task.

Both backends start here: composer steps this task directly; the batch backend
compiles the same MJCF and steps the MjModel in C.
"""
from __future__ import annotations

import numpy as np
from dm_control.locomotion import soccer
from dm_control.locomotion.soccer import team as team_lib

from envs.config import EnvConfig
from envs.start import StartState, sample_start, steer_angle

_HOME_RGBA = (0.1, 0.3, 0.9, 1.0)
_AWAY_RGBA = (0.9, 0.2, 0.1, 1.0)
THROW_IN_Z = 0.5  # dm_control soccer's throw-in height


def goal_mouth(arena) -> np.ndarray:
    """The centre of the defenders' goal mouth on the goal line (x, y): what scripted defenders
    guard. (The events' goal_mid is the goal detector's centre, behind the line.)"""
    return np.array([arena.field.upper[0], arena.away_goal.mid[1]], float)


def off_pitch(cfg: EnvConfig, k: int):
    """Where absent defender k stands (x, y, heading): beyond the side wall. It collides with
    nothing there (its geoms' contype and conaffinity are 0), so it cannot touch the play."""
    return (2.0 * k, -(cfg.pitch_size[1] + 5.0), 0.0)


class Walker(soccer.BoxHead):
    """BoxHead that remembers its attachment frame; a pinned one gets no root joints,
    so it is welded to the pitch where its frame is put."""

    def _build(self, pinned=False, **kwargs):
        super()._build(**kwargs)
        self.pinned = pinned
        self.frame = None

    def create_root_joints(self, attachment_frame):
        self.frame = attachment_frame
        if not self.pinned:
            super().create_root_joints(attachment_frame)


class _StartInitializer(soccer.Initializer):
    def __call__(self, task, physics, random_state):
        task.place(physics, sample_start(task.rng, task.episode_cfg))


class ScenarioTask(soccer.Task):
    """soccer.Task with per-attacker touch sensors, seeded placement and throw-ins
    drawn from the scenario's own Generator (`rng`), and no reward of its own."""

    def __init__(self, cfg: EnvConfig, rng: np.random.Generator):
        self.cfg = cfg
        self.rng = rng
        attackers = [soccer.Player(team_lib.Team.HOME, Walker(name=f"attacker_{i}", marker_rgba=_HOME_RGBA))
                     for i in range(2)]
        defenders = [soccer.Player(team_lib.Team.AWAY, Walker(name=f"defender_{i}", marker_rgba=_AWAY_RGBA,
                                                              pinned=cfg.pin_defenders))
                     for i in range(cfg.defenders)]
        self.attackers = [p.walker for p in attackers]
        self.defenders = [p.walker for p in defenders]
        super().__init__(players=attackers + defenders,
                         arena=soccer.Pitch(size=tuple(cfg.pitch_size)),
                         ball=soccer.SoccerBall(),
                         initializer=_StartInitializer(),
                         control_timestep=cfg.control_timestep)
        self.set_timesteps(physics_timestep=cfg.physics_timestep,
                           control_timestep=cfg.control_timestep)
        # One contact sensor per attacker: the ball's own tracker credits one player per substep.
        self.touch_sensors = [
            self.arena.mjcf_model.sensor.add("contact", name=f"{w.mjcf_model.model}_touches_ball",
                                             subtree1=w.root_body, geom2=self.ball.geom,
                                             num=1, data="found")
            for w in self.attackers]
        self.touch = np.zeros(2, bool)
        self.episode_cfg = cfg  # the task this episode plays (a stage of several tasks sets it)
        self.contacts = {}  # defender index -> its geoms' (contype, conaffinity) as compiled

    # --- placement -----------------------------------------------------------
    def place(self, physics, start: StartState) -> None:
        present = len(start.defenders)
        absent = [off_pitch(self.cfg, k) for k in range(present, len(self.defenders))]
        for k, walker in enumerate(self.defenders):
            geoms = physics.bind(walker.mjcf_model.find_all("geom"))
            if k not in self.contacts:  # as compiled, to give back when the defender returns
                self.contacts[k] = (geoms.contype.copy(), geoms.conaffinity.copy())
            geoms.contype, geoms.conaffinity = (0, 0) if k >= present else self.contacts[k]
        for walker, (x, y, heading) in zip(self.attackers + self.defenders,
                                           list(start.attackers) + list(start.defenders) + absent):
            if walker.pinned:
                physics.bind(walker.frame).pos = [x, y, 0.0]
            else:
                physics.bind(walker._root_joints).qpos = [x, y, 0.0]
            physics.bind(walker.mjcf_model.find_all("joint")).qpos = 0.0
            physics.bind(walker.mjcf_model.find("joint", "steer")).qpos = steer_angle(heading)
        self.ball.set_pose(physics, [start.ball[0], start.ball[1], 0.0])

    def _throw_in(self, physics, random_state, ball):
        x, y, _ = physics.bind(ball.geom).xpos
        shrink = self.rng.uniform([0.7, 0.7], [0.9, 0.9])
        ball.set_pose(physics, [x * shrink[0], y * shrink[1], THROW_IN_Z])
        ball.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        ball.initialize_entity_trackers()
        physics.forward()  # derived quantities follow the moved ball before the next substep

    # --- hooks ---------------------------------------------------------------
    def before_step(self, physics, actions, random_state):
        # soccer.Task.before_step, with the throw-in only under ball_out=throw_in
        self.touch[:] = False
        for player, action in zip(self.players, actions):
            player.walker.apply_action(physics, action, random_state)
        if self.cfg.ball_out == "throw_in" and self.arena.detected_off_court():
            self._throw_in(physics, random_state, self.ball)
        self.positions_before = self.positions(physics)  # the step's start, after any throw-in

    def positions(self, physics):
        """(ball xy (2,), attackers' root xy (2, 2)): what envs.events.distances needs."""
        return (physics.bind(self.ball.geom).xpos[:2].copy(),
                np.stack([physics.bind(w.root_body).xpos[:2] for w in self.attackers]))

    def after_substep(self, physics, random_state):
        super().after_substep(physics, random_state)
        self.touch |= physics.bind(self.touch_sensors).sensordata > 0

    def initialize_episode(self, physics, random_state):
        super().initialize_episode(physics, random_state)
        self.touch[:] = False

    def get_reward(self, physics):
        return [np.zeros((), np.float32) for _ in self.players]

    def should_terminate_episode(self, physics):
        return False  # the vectorised env applies envs.events rules itself
