"""Fast backend: the composer scenario's compiled model, N copies stepped together in C
by `mujoco.batch.Batch`, with observations and events computed by vectorised numpy.

Parity with envs.composer_backend is the contract (tests/test_batch_parity.py): the
same seed and actions give the same observations, events and episode ends. Each
piece of composer behaviour mirrored here names its origin in a comment.
"""
from __future__ import annotations

import mujoco
import numpy as np
from dm_control import mjcf
from mujoco import batch as mj_batch

from envs import layout
from envs.composer_backend import ComposerScenario
from envs.config import EnvConfig
from envs.events import combine, distances
from envs.scene import THROW_IN_Z, goal_mouth, off_pitch
from envs.start import sample_start, steer_angle
from opponents import Scene, Team

_VEL = mujoco.mjtStage.mjSTAGE_VEL.value
_NONE = mujoco.mjtStage.mjSTAGE_NONE.value
# compiled scenarios by model_key, a few per process: a run builds one environment to train and
# one per evaluation, mostly of one model, and building and compiling the MJCF is most of their
# start-up (each Batch steps a copy of the model; the template is only read for its structure:
# ids, sensors, the arena's lines)
_TEMPLATES: dict = {}
_KEEP = 8


def model_key(cfg: EnvConfig) -> tuple:
    """The fields envs/scene.py builds the MJCF from: configs equal in these compile one model
    (start regions, time limits, opponents' policies and the observation are the run's own)."""
    return cfg.defenders, cfg.pin_defenders, tuple(cfg.pitch_size), cfg.control_timestep, cfg.physics_timestep


def _template(cfg: EnvConfig) -> ComposerScenario:
    key = model_key(cfg)
    if key not in _TEMPLATES:
        if len(_TEMPLATES) >= _KEEP:
            _TEMPLATES.pop(next(iter(_TEMPLATES))).env.close()
        _TEMPLATES[key] = ComposerScenario(cfg, 0)
    return _TEMPLATES[key]


def _sensor_cols(physics, sensors) -> list:
    cols = []
    for s in sensors:
        sid = physics.bind(s).element_id
        adr, dim = physics.model.sensor_adr[sid], physics.model.sensor_dim[sid]
        cols.extend(range(adr, adr + dim))
    return cols


def _landmarks(arena, away: bool) -> list:
    """dm_control soccer observables.py: the landmarks and their features (home team); the away
    team's under their mirrored names (envs/layout.py: MIRROR)."""
    home = [
        ("team_goal_back_right", arena.home_goal.lower[:2]), ("team_goal_mid", arena.home_goal.mid),
        ("team_goal_front_left", arena.home_goal.upper[:2]), ("field_front_left", arena.field.upper),
        ("opponent_goal_back_left", arena.away_goal.upper[:2]), ("opponent_goal_mid", arena.away_goal.mid),
        ("opponent_goal_front_right", arena.away_goal.lower[:2]), ("field_back_right", arena.field.lower),
    ]
    feature = dict(home)
    return [(name, feature[layout.MIRROR[name]]) for name, _ in home] if away else home


class _Layout:
    """Where each observation piece of each player of one team comes from in MuJoCo's arrays:
    the attackers (home), or with `away` the defenders as a learner sees them."""

    def __init__(self, template: ComposerScenario, cfg: EnvConfig, away: bool = False):
        task, ph = template.task, template.physics
        self.sl = layout.slices(cfg.max_defenders, cfg.history_obs, away)
        self.landmarks = _landmarks(task.arena, away)
        players = task.defenders if away else task.attackers
        others = ((["teammate_0"] if len(players) > 1 else []) + ["opponent_0", "opponent_1"] if away
                  else ["teammate_0"] + [f"opponent_{k}" for k in range(cfg.defenders)])
        self.src, self.dst = [], []  # per player: sensordata columns -> observation columns
        self.root, self.kick_q, self.kick_v = [], [], []
        for i, w in enumerate(players):
            sensors = {
                "end_effectors_pos": w.end_effectors_pos_sensors,
                "sensors_accelerometer": [w.mjcf_model.find("sensor", "sensor_torso_accel")],
                "sensors_gyro": [w.mjcf_model.find("sensor", "sensor_torso_gyro")],
                "sensors_velocimeter": [w.mjcf_model.find("sensor", "sensor_torso_vel")],
                "ball_ego_position": [w.ball_ego_pos_sensor],
                "ball_ego_linear_velocity": [w.ball_ego_linvel_sensor],
                "ball_ego_angular_velocity": [w.ball_ego_angvel_sensor],
            }
            for prefix in others:
                for piece in ("ego_position", "ego_linear_velocity", "ego_orientation"):
                    name = f"{prefix}_{piece}"
                    if name in self.sl:
                        sensors[name] = w.obs_on_other[name]
            src, dst = [], []
            for name, elems in sensors.items():
                cols = _sensor_cols(ph, elems)
                s = self.sl[name]
                assert len(cols) == s.stop - s.start, name
                src.extend(cols)
                dst.extend(range(s.start, s.stop))
            self.src.append(np.array(src))
            self.dst.append(np.array(dst))
            self.root.append(ph.bind(w.root_body).element_id)
            kick = w.mjcf_model.find("joint", "kick")
            self.kick_q.append(int(ph.bind(kick).qposadr))
            self.kick_v.append(int(ph.bind(kick).dofadr))
        # per slot of another player who may be absent: (defenders needed, its columns), zeroed in
        # an episode with fewer defenders; its presence column is among them
        if away:
            slots = [(2, layout.AWAY_TEAMMATE)] if len(players) > 1 else []
        else:
            slots = [(k + 1, layout.defender_slot(k)) for k in range(cfg.defenders)]
        self.present = [self.sl[pieces[0][0]].start for _, pieces in slots]
        self.slot = [(need, np.r_[tuple(self.sl[n] for n, _ in pieces)]) for need, pieces in slots]


class BatchVecEnv:
    """Same interface as envs.composer_backend.ComposerVecEnv."""

    num_attackers = 2

    def __init__(self, cfg: EnvConfig, num_envs: int, seed: int, nthread: int = 2, tasks=None):
        self.cfg = cfg
        self.num_envs = num_envs
        self.tasks = tasks or [cfg]  # cfg is compiled: the most defenders of any task
        self.task = np.zeros(num_envs, int)
        self.defenders = np.full(num_envs, cfg.defenders)  # present this episode, per environment
        self.draw_tasks = lambda ids: np.zeros(len(ids), int)  # the caller's sampler replaces it
        self.obs_dim = layout.obs_dim(cfg.max_defenders, cfg.history_obs)
        template = _template(cfg)  # the compiled MJCF; ids come from it
        ph, task = template.physics, template.task
        self.model = ph.model._model
        self.batch = mj_batch.Batch(self.model, nsim=num_envs, nthread=min(nthread, num_envs),
                                    persistent=True)
        self.L = _Layout(template, cfg)
        self.A = _Layout(template, cfg, away=True) if task.defenders else None  # learned defenders' view
        self.away_dim = layout.obs_dim(0, cfg.history_obs, away=True)
        self.qpos, self.qvel, self.ctrl = (self.batch.bind(n) for n in ("qpos", "qvel", "ctrl"))
        self.sensordata, self.xpos, self.xmat, self.geom_xpos = (
            self.batch.bind(n) for n in ("sensordata", "xpos", "xmat", "geom_xpos"))
        self.touch_cols = [_sensor_cols(ph, [s])[0] for s in task.touch_sensors]
        self.act_idx = np.concatenate([ph.bind(w.actuators).element_id for w in task.attackers])
        self.ball_geom = ph.bind(task.ball.geom).element_id
        ball_joint = mjcf.get_attachment_frame(task.ball.mjcf_model).freejoint
        self.ball_qpos = int(ph.bind(ball_joint).qposadr)
        self.ball_dof = int(ph.bind(ball_joint).dofadr)
        a = task.arena
        self.away_goal = (a.away_goal.lower, a.away_goal.upper)
        self.home_goal = (a.home_goal.lower, a.home_goal.upper)
        self.field = (a.field.lower, a.field.upper)
        self.goal_mid = np.asarray(a.away_goal.mid[:2], float)
        # per walker: root x/y/z qpos (None when pinned), its frame body, steer qpos, all joints' qpos
        self.walkers = []
        for w in task.attackers + task.defenders:
            root = None if w.pinned else ph.bind(w._root_joints).qposadr
            self.walkers.append(dict(root=root, frame=ph.bind(w.frame).element_id,
                                     steer=int(ph.bind(w.mjcf_model.find("joint", "steer")).qposadr),
                                     joints=ph.bind(w.mjcf_model.find_all("joint")).qposadr))
        # the defenders' policies (opponents/): their actuators and what their Scene reads
        self.def_act = np.concatenate([ph.bind(w.actuators).element_id for w in task.defenders] or [[]]).astype(int)
        self.def_root = np.array([ph.bind(w.root_body).element_id for w in task.defenders], int)
        self.def_steer = np.array([ph.bind(w.mjcf_model.find("joint", "steer")).dofadr for w in task.defenders], int)
        # their root x, y velocity columns; pinned defenders have none
        self.def_vel = None if cfg.pin_defenders or not task.defenders else np.array(
            [ph.bind(w._root_joints[:2]).dofadr for w in task.defenders], int)
        self.own_goal = goal_mouth(a)
        self.body_pos = self.batch.expand("body_pos") if cfg.pin_defenders and task.defenders else None
        # a task with fewer defenders takes the others out of play (envs.scene.ScenarioTask.place)
        self.ghosts = None
        if min(t.defenders for t in self.tasks) < cfg.defenders:
            self.ghosts = [ph.bind(w.mjcf_model.find_all("geom")).element_id for w in task.defenders]
            self.contype, self.conaffinity = self.batch.expand("geom_contype"), self.batch.expand("geom_conaffinity")
            self.contacts = (self.model.geom_contype.copy(), self.model.geom_conaffinity.copy())
        seeds = np.random.SeedSequence(seed).generate_state(num_envs)
        self.rngs = [np.random.default_rng(int(s)) for s in seeds]
        self.team = Team(self.tasks, seeds, cfg.defenders)
        self.learned = self.team.learned
        self.away_obs = self.away_final_obs = None  # (N, defenders, D') when a task's defenders learn
        self.prev_action = np.zeros((num_envs, 2, 3))
        self.steps = np.zeros(num_envs, int)
        self.touched = np.zeros((num_envs, 2), bool)
        self.off_court = np.zeros(num_envs, bool)
        self._record = None  # step's substep records, reused

    # --- episodes --------------------------------------------------------------
    def _reset_ids(self, ids: np.ndarray) -> None:
        ids = np.asarray(ids, np.int32)
        self.batch.reset(ids, stage=_NONE)  # mj_resetData, as composer's reset_context
        for i, k in zip(ids, self.draw_tasks(ids)):
            task = self._set_task(i, k)
            start = sample_start(self.rngs[i], task)
            absent = [off_pitch(self.cfg, d) for d in range(task.defenders, self.cfg.defenders)]
            poses = list(start.attackers) + list(start.defenders) + absent
            for w, (x, y, heading) in zip(self.walkers, poses):
                if w["root"] is None:
                    self.body_pos[i, w["frame"]] = [x, y, 0.0]
                else:
                    self.qpos[i, w["root"]] = [x, y, 0.0]
                self.qpos[i, w["joints"]] = 0.0
                self.qpos[i, w["steer"]] = steer_angle(heading)
            self.qpos[i, self.ball_qpos:self.ball_qpos + 2] = start.ball
            self.qpos[i, self.ball_qpos + 2] = 0.0
        self.batch.forward(ids)  # mj_forward, as on leaving reset_context
        self.prev_action[ids] = 0.0
        self.steps[ids] = 0
        self.touched[ids] = False
        # the field detector is updated at episode start: a ball placed outside is thrown in
        self.off_court[ids] = ~_inside(self.geom_xpos[ids, self.ball_geom, :2], *self.field)

    def _set_task(self, i: int, k: int) -> EnvConfig:
        """Environment i plays task k: its defenders beyond the task's collide with nothing."""
        task = self.tasks[k]
        self.task[i], self.defenders[i] = k, task.defenders
        if self.ghosts is not None:
            for d, geoms in enumerate(self.ghosts):
                out = d >= task.defenders
                self.contype[i, geoms] = 0 if out else self.contacts[0][geoms]
                self.conaffinity[i, geoms] = 0 if out else self.contacts[1][geoms]
        return task

    def reset(self) -> np.ndarray:
        self._reset_ids(np.arange(self.num_envs))
        if self.learned:
            self.away_obs = self._observe(away=True)
        return self._observe()

    def _throw_in(self, ids: np.ndarray) -> None:
        # dm_control soccer Task._throw_in, run in before_step when the ball is off court
        for i in ids:
            x, y = self.geom_xpos[i, self.ball_geom, :2]
            shrink = self.rngs[i].uniform([0.7, 0.7], [0.9, 0.9])
            self.qpos[i, self.ball_qpos:self.ball_qpos + 3] = [x * shrink[0], y * shrink[1], THROW_IN_Z]
            self.qvel[i, self.ball_dof:self.ball_dof + 6] = 0.0
        self.batch.forward(np.asarray(ids, np.int32))

    # --- stepping --------------------------------------------------------------
    def step(self, actions: np.ndarray, away: np.ndarray = None):
        """actions (N, 2, 3) -> obs (N, 2, D), Events over N, final_obs (N, 2, D): the
        observation at the end of this step, before an ended episode's reset. away (N, defenders,
        3): the learned defenders' actions; then away_obs and away_final_obs are theirs."""
        n = self.num_envs
        actions = np.clip(actions, -1.0, 1.0)
        self.ctrl[:, self.act_idx] = actions.reshape(n, -1)
        if self.team.moves:  # from the state this step starts in, before any throw-in (as composer)
            self.ctrl[:, self.def_act] = self.team.act(self._scene(), self.task, away).reshape(n, -1)
        self.prev_action[:] = actions
        if self.cfg.ball_out == "throw_in" and self.off_court.any():
            self._throw_in(np.flatnonzero(self.off_court))
        before = self._positions()
        # all substeps in one call, recording each one's starting state; then the new state's
        # position and velocity stages. Bit for bit what composer's legacy step (mj_step2, then
        # mj_step1) leaves after every substep, read here from records 1.. and the final state.
        self._record = self.batch.rollout(self.cfg.substeps, record=("sensordata", "geom_xpos"), out=self._record)
        self.batch.forward(stage=_VEL)
        touch = ((self._record["sensordata"][:, 1:, self.touch_cols] > 0).any(1)
                 | (self.sensordata[:, self.touch_cols] > 0))
        ball = self.geom_xpos[:, self.ball_geom]
        path = np.concatenate([self._record["geom_xpos"][:, 1:, self.ball_geom], ball[:, None]], axis=1)
        goal = _inside(path, *self.away_goal).any(1)  # goal detectors retain substep detections
        own_goal = _inside(path, *self.home_goal).any(1)
        self.off_court = ~_inside(ball[:, :2], *self.field)  # the field detector: last substep only
        self.steps += 1
        events = combine(self.cfg, touch, self.touched, goal, own_goal, self.off_court.copy(), self.steps,
                         distances(*before, *self._positions(), self.goal_mid), task=self.task)
        self.touched = events.touched.copy()
        final_obs = self._observe()
        if self.learned:
            self.away_final_obs = self.away_obs = self._observe(away=True)
        obs = final_obs
        done = np.flatnonzero(events.done)
        if done.size:
            obs = final_obs.copy()
            self._reset_ids(done)
            obs[done] = self._observe()[done]
            if self.learned:
                self.away_obs = self.away_final_obs.copy()
                self.away_obs[done] = self._observe(away=True)[done]
        return obs, events, final_obs

    def _scene(self) -> Scene:
        return Scene.from_arrays(self.geom_xpos[:, self.ball_geom, :2], self.qvel[:, self.ball_dof:self.ball_dof + 2],
                                 self.xpos[:, self.def_root], self.xmat[:, self.def_root], self._def_velocity(),
                                 self.qvel[:, self.def_steer],
                                 self.xpos[:, self.L.root, :2], self.own_goal)

    def _def_velocity(self) -> np.ndarray:
        if self.def_vel is None:  # pinned defenders do not move
            return np.zeros((self.num_envs, len(self.def_root), 2))
        return self.qvel[:, self.def_vel]

    def _positions(self):
        """(ball xy (N, 2), attackers' xy (N, 2, 2)): what envs.events.distances needs."""
        return (self.geom_xpos[:, self.ball_geom, :2].copy(),
                np.stack([self.xpos[:, r, :2] for r in self.L.root], axis=1))

    def stagger(self, steps: np.ndarray) -> None:
        """Start each environment's running episode `steps[i]` control steps in, so the
        first episodes of a stage end at different steps (new stages start in lockstep).
        Returns the observation, whose time_left follows."""
        self.steps[:] = steps
        if self.learned:
            self.away_obs = self._observe(away=True)
        return self._observe()

    def _observe(self, away: bool = False) -> np.ndarray:
        """(N, 2, D) the attackers' observations; away: (N, defenders, D') the learned defenders'."""
        L, n = (self.A if away else self.L), self.num_envs
        obs = np.zeros((n, len(L.root), self.away_dim if away else self.obs_dim))
        prev = self.ctrl[:, self.def_act].reshape(n, -1, 3) if away else self.prev_action
        for i in range(len(L.root)):
            o = obs[:, i]
            o[:, L.dst[i]] = self.sensordata[:, L.src[i]]
            root_pos = self.xpos[:, L.root[i]]
            xmat = self.xmat[:, L.root[i]].reshape(n, 3, 3)
            o[:, L.sl["body_height"]] = root_pos[:, 2:3]
            o[:, L.sl["joints_pos"]] = self.qpos[:, L.kick_q[i]][:, None]
            o[:, L.sl["joints_vel"]] = self.qvel[:, L.kick_v[i]][:, None]
            o[:, L.sl["prev_action"]] = prev[:, i]
            o[:, L.sl["world_zaxis"]] = xmat[:, 2]
            o[:, L.present] = 1.0
            if self.ghosts is not None:  # a task with fewer defenders: theirs are zeros, presence 0
                for need, cols in L.slot:
                    o[np.ix_(self.defenders < need, cols)] = 0.0
            for name, feature in L.landmarks:
                d = len(feature)  # legacy_base.add_egocentric_vector: (feature - origin) @ xmat
                delta = feature[None] - root_pos[:, :d]
                o[:, L.sl[name]] = np.einsum("nj,njk->nk", delta, xmat[:, :d, :d])
        if self.cfg.history_obs:
            fill = layout.fill_away_history if away else layout.fill_history
            fill(obs, self.touched, self.steps, self.cfg.max_steps)
        return obs

    # --- checkpointing ---------------------------------------------------------
    def state_dict(self) -> dict:
        return {"state": self.batch.state.copy(), "prev_action": self.prev_action.copy(), "task": self.task.copy(),
                "steps": self.steps.copy(), "touched": self.touched.copy(),
                "off_court": self.off_court.copy(), "rngs": [r.bit_generator.state for r in self.rngs],
                "opponents": self.team.state_dict(),
                "body_pos": None if self.body_pos is None else self.body_pos.copy()}

    def load_state_dict(self, s: dict) -> None:
        self.batch.state[:] = s["state"]
        if self.body_pos is not None:
            self.body_pos[:] = s["body_pos"]
        self.prev_action[:], self.steps[:] = s["prev_action"], s["steps"]
        for i, k in enumerate(s.get("task", self.task)):  # checkpoints before task mixtures: task 0
            self._set_task(i, k)
        self.touched[:], self.off_court[:] = s["touched"], s["off_court"]
        for r, st in zip(self.rngs, s["rngs"]):
            r.bit_generator.state = st
        self.team.load_state_dict(s.get("opponents"))  # checkpoints before opponents/ have none
        self.batch.forward()  # derived arrays (xpos, ...) follow the restored state

    def close(self) -> None:
        pass


def _inside(p: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    d = len(lower)  # props.PositionDetector._is_in_zone: strict, over the detector's dims
    return np.all((p[..., :d] > lower) & (p[..., :d] < upper), axis=-1)

