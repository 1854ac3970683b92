"""The orchestrator: runs a curriculum's stages in order and writes the run directory.

One training episode is one environment's episode from reset to its end; N
environments run at once, and every finished episode is a metrics row and is
handed to the agent (agents/base.py), which learns when it decides to. When a
stage's criterion fires, the episodes still running in the other environments
are discarded, and the next stage starts fresh environments with the same weights.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import torch
from tqdm import tqdm

from agents import Transition, make_agent
from agents.base import Agent, updates_side_by_side
from config_error import ConfigError
from curriculum.away import AwayReward, AwayTeam, anchor_attackers, saved_team
from curriculum.evaluation import panel, play_episodes
from curriculum.experiment import ExperimentConfig
from curriculum.promotion import Promotion
from curriculum.restart import digest, full_config
from curriculum import checkpoint as checkpoints, provenance
from curriculum.run_dir import CsvLog, RunDirError, read_rows, write_json
from curriculum.samplers import SAMPLERS, column_kinds
from curriculum.scores import EpisodeScores
from curriculum.stages import external, learned_count, planned_episodes, scaled_stages, stage_sampler, stage_tasks
from curriculum.stop import Stopped, StopSignals
from envs import layout, make_vec_env
from envs.config import model_config
from loggers import make_logger
from opponents import label, resolve
from rewards import Reward, RewardConfig, TaskRewards

CURRICULUM_COLUMNS = ["row", "episode", "stage", "stage_name", "sampler", "rehearse"]  # + per task
EVAL_COLUMNS = ["eval", "episode", "stage", "stage_name", "final_stage_episode", "env_steps", "sim_seconds",
                "success_rate", "mean_return", "mean_length"]
PANEL_COLUMNS = ["success", "return", "length"]  # per member of eval.opponents: success_<member>, ...
STOP_WAIT = 512  # control steps a stopped run goes on for at most, waiting for a rollout's end


class TrainingError(RuntimeError):
    """Training cannot go on (NaN in the learner); the last good checkpoint is kept."""


class Pruned(Exception):
    """Raised by a report hook to stop a run early (Optuna pruning)."""


def stage_reward(base: RewardConfig, overrides) -> RewardConfig:
    """The base terms with the stage's weights set or added (rewards.Reward validates them);
    a term's other options stay as the base declares them."""
    terms = dict(base.terms)
    for name, weight in overrides.items():
        terms[name] = {**dict(terms.get(name) or {}), "weight": weight}
    return RewardConfig(name=base.name, terms=terms)


class Progress:
    """A tqdm bar on stderr when it is a TTY (episodes, a smoothed rate, ETA once it has one,
    stage, success over the window, steps/s); otherwise only the stage changes are printed."""

    def __init__(self, enabled: bool, planned: int, done: int = 0):
        self.bar = tqdm(total=planned, initial=done, unit="ep", smoothing=0.05, dynamic_ncols=True,
                        disable=not (enabled and sys.stderr.isatty()), file=sys.stderr)

    def update(self, stage, episode, rate, steps_per_s) -> None:
        if self.bar.disable or episode == self.bar.n:
            return
        self.bar.set_postfix_str(f"{stage}  success {rate:5.1%}  {steps_per_s:6.0f} steps/s", refresh=False)
        self.bar.update(episode - self.bar.n)

    def message(self, text: str) -> None:
        if self.bar.disable:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()
        else:
            self.bar.write(text, file=sys.stderr)

    def close(self) -> None:
        self.bar.close()


class Orchestrator:
    def __init__(self, cfg: ExperimentConfig, run_dir: Path, checkpoint: Optional[dict] = None,
                 report: Optional[Callable[[int, float, bool], None]] = None):
        self.cfg, self.run_dir = cfg, Path(run_dir)
        self.report = report  # report(scheduled_episode, eval_success_rate, ask_pruner) after each eval
        # as plain data once: every checkpoint records it, and converting costs 0.1 s a time
        self.config = full_config(cfg)
        self.digest = digest(self.config)  # a study run again recognises this run by it (curriculum/restart.py)
        self.stages = scaled_stages(cfg.curriculum)
        # per stage: its own tasks, then (with rehearse) every earlier stage's; Events.task indexes this list
        own = [stage_tasks(cfg.env, s, n) for n, s in self.stages]
        self.own_tasks = [len(o) for o in own]
        self.stage_tasks = [o + ([t for e in own[:si] for t in e] if s.rehearse > 0 else [])
                            for si, (o, (_, s)) in enumerate(zip(own, self.stages))]
        self.stage_envs = [model_config([t.env for t in tasks]) for tasks in self.stage_tasks]
        self.stage_rewards = [TaskRewards([Reward(stage_reward(cfg.reward, t.reward)) for t in tasks])
                              for tasks in self.stage_tasks]
        self.eval_task = own[-1][-1]  # the final stage's last task: what evaluation plays
        self.eval_reward = Reward(stage_reward(cfg.reward, self.eval_task.reward))
        # eval.opponents: every evaluation plays each member; eval.csv has a column set per member
        self.panel = panel(cfg) or [(None, self.eval_task.env)]
        self.terms = sorted({t for r in self.stage_rewards for t in r.names})
        self.task_names = list(dict.fromkeys(t.name for o in own for t in o))
        # opponent=learn: per stage, how many defenders the away learner plays (0: none)
        # per stage: who plays the defenders from their own observations (learn: the away learner,
        # saved: opponent.saved's defenders; None: scripted) and how many
        self.kinds = [external(tasks, f"curriculum.stages.{n}") for tasks, (n, _) in zip(self.stage_tasks, self.stages)]
        self.learned = [count if kind == "learn" else 0 for kind, count in self.kinds]
        self.external = any(kind for kind, _ in self.kinds)
        self.away_columns = ["attackers", "opponent", "away_return"] if self.external else []
        self.columns = (["episode", "stage", "stage_name", "stage_episode", "task", "env_steps", "length",
                         "success", "return", "extrinsic", "shaping"] + self.away_columns + [f"r_{t}" for t in self.terms]
                        + ["touched_0", "touched_1", "goal", "own_goal", "ball_out", "timeout", "sim_seconds", "wall_seconds"])
        torch.set_num_threads(cfg.sim.torch_threads)  # MuJoCo's threads need the other cores
        spec = layout.spec(cfg.env.max_defenders, cfg.env.history_obs)
        self.agent = make_agent(cfg.agent, spec.dim, cfg.sim.num_envs, seed=cfg.seed, obs_spec=spec)
        self.agent.update_threads = cfg.sim.nthread
        self.layout = checkpoints.layout_of(cfg.env.max_defenders, cfg.env.history_obs)
        self._set_up_opponents(cfg, spec)
        for name, stage in self.stages:
            sampler = stage_sampler(stage, f"curriculum.stages.{name}")[0]
            if SAMPLERS[sampler].uses_scores and type(self.agent).values is Agent.values:
                raise ConfigError(f"curriculum.stages.{name}.sampler={sampler!r} scores episodes by the "
                                  f"learner's values, and agent {cfg.agent['name']!r} has none; "
                                  "use another sampler or an agent with a value function")
        self.state = dict(stage=0, episodes=0, env_steps=0, sim_seconds=0.0, evals=0, updates=0, wall=0.0,
                          stage_log=[], last_eval=None, recent_evals=[], final_window=[], curriculum_rows=0)
        self.resume_point = None  # a mid-stage checkpoint, consumed by the first _run_stage
        if checkpoint is not None:  # read and checked by curriculum.checkpoint
            if checkpoint["layout"] != self.layout:
                raise RunDirError(f"resume={self.run_dir}: {self.run_dir / checkpoints.CHECKPOINT} was written for "
                                  f"observation layout {checkpoint['layout']}, and this run's is {self.layout}")
            self.agent.load_state_dict(checkpoint["agent"])
            if self.away is not None:
                self.away.load_state_dict(checkpoint["away"])
            if self.saved is not None:
                self.saved_rng.bit_generator.state = checkpoint["saved_rng"]
            self.state = checkpoint["progress"]
            if checkpoint["mid_stage"]:
                if checkpoint["env"] is None:
                    raise RunDirError(f"resume={self.run_dir}: the run used sim=composer, whose "
                                      "environments are not checkpointed; resume needs sim=batch")
                self.resume_point = checkpoint
        # the views first: one that cannot start (a bad tracking URI) stops the run before it writes
        self.log = make_logger(cfg.logger, self.run_dir, [(n, s.window) for n, s in self.stages],
                               _flat(self.config), tuple(column_kinds()))
        self.provenance = provenance.record(self.run_dir, cfg.sim.nthread, cfg.sim.torch_threads,
                                            resumed=checkpoint is not None)
        # rows the checkpoint accounts for are kept; later ones are replayed (0 on a fresh run)
        self.metrics = CsvLog(self.run_dir / "metrics.csv", self.columns, keep_rows=self.state["episodes"])
        self.evals = CsvLog(self.run_dir / "eval.csv", EVAL_COLUMNS + [
            f"{k}_{m}" for m, _ in self.panel if m is not None for k in PANEL_COLUMNS]
            + ([] if self.away is None else list(self.away.ratings_row()))
            + [f"defended_{name}" for name, _ in self.anchors], keep_rows=self.state["evals"])
        self.updates = CsvLog(self.run_dir / "updates.csv", ["update", "episode", "env_steps",
                                                             *self.agent.stats_keys],
                              keep_rows=self.state["updates"])
        self.curriculum = CsvLog(self.run_dir / "curriculum.csv", CURRICULUM_COLUMNS + [
            f"{k}_{t}" for t in self.task_names for k in column_kinds()],
            keep_rows=self.state.get("curriculum_rows", 0))
        self.away_updates = None if self.away is None else CsvLog(
            self.run_dir / "away_updates.csv", ["update", "episode", "env_steps", *self.away.agent.stats_keys],
            keep_rows=self.state.get("away_updates", 0))
        self.ratings = None if self.away is None else CsvLog(  # every rated player, at each evaluation and stage end
            self.run_dir / "ratings.csv", ["episode", "player", "rating", "games"],
            keep_rows=self.state.get("ratings_rows", 0))
        if checkpoint is not None:  # the view again from the rows the checkpoint kept
            self.log.rebuild(*(read_rows(self.run_dir / f)
                               for f in ("metrics.csv", "eval.csv", "updates.csv", "curriculum.csv")))
        self.planned = planned_episodes(cfg.curriculum)
        self.progress = Progress(cfg.progress, self.planned, self.state["episodes"])


    def _set_up_opponents(self, cfg, spec) -> None:
        """Who plays the defenders that act from their own observations: the away learner (its
        pools and ratings, the anchors it is read against), a finished run's saved defenders, and
        their reward; metrics.csv's opponent labels."""
        self.away = None if not any(self.learned) else AwayTeam(
            cfg.opponent, cfg.agent, max(self.learned), cfg.sim.num_envs, cfg.env.history_obs,
            seed=cfg.seed + 100_003, threads=cfg.sim.nthread, attackers=self.agent, run_dir=self.run_dir,
            make_attacker=lambda: make_agent(cfg.agent, spec.dim, cfg.sim.num_envs, seed=cfg.seed, obs_spec=spec),
            attacker_layout=self.layout)
        # checked in every run, played where the final task's defenders learn: a study may declare
        # them for all its conditions
        anchors = anchor_attackers(cfg.opponent, self.layout, layout.slices(cfg.env.max_defenders, cfg.env.history_obs))
        read = self.away is not None and learned_count([self.eval_task], "the final task")
        if anchors and not read:
            print("stepwise: warning: opponent.anchors not played: the final task's defenders are scripted "
                  "(anchors read the defender learner: env.opponents=learn)", file=sys.stderr, flush=True)
        self.anchors = anchors if read else []
        saved = {count for kind, count in self.kinds if kind == "saved"}
        if cfg.opponent.saved is not None and not saved:
            raise ConfigError(f"opponent.saved={cfg.opponent.saved}: no task plays opponent `saved`; "
                              "give a stage env.opponents: saved, or drop opponent.saved")
        self.saved = None if not saved else saved_team(cfg.opponent, max(saved), cfg.env.history_obs)
        self.away_reward = AwayReward(cfg.opponent.reward)  # the defenders' step reward (learn, saved)
        self.saved_rng = np.random.default_rng([cfg.seed, 47])  # the saved defenders' sampled actions
        eval_kind = external([self.eval_task], "the final task")[0]
        self.eval_away = {"learn": None if self.away is None else self.away.agent, "saved": self.saved}.get(eval_kind)
        slots = [[resolve(t.env.opponents, t.env.opponent_speed, t.env.defenders, t.env.max_defenders)
                  for t in tasks] for tasks in self.stage_tasks]
        self.labels = None if not self.external else [[label(s) for s in st] for st in slots]  # metrics.csv's `opponent`
        # per stage and task: are its defenders played from their own observations (a mixture may
        # also hold scripted tasks, whose environments the away learner acts in but does not learn from)
        self.learned_tasks = [np.array([any(x.learned for x in s) for s in st]) for st in slots]

    # --- the run ------------------------------------------------------------------
    def run(self) -> dict:
        self.t0 = time.time() - self.state["wall"]
        status, reason = "finished", None
        with StopSignals() as self.stop:
            try:
                while self.state["stage"] < len(self.stages):
                    self._run_stage(self.state["stage"])
            except Pruned as e:
                status, reason = "pruned", str(e)
            except TrainingError as e:
                status, reason = "failed", str(e)
            except Stopped as e:
                status, reason = "stopped", str(e)
            finally:
                for log in self._csvs():
                    log.close()
                self.progress.close()
            if status == "stopped":  # no summary: the run is unfinished, and resumes
                self.log.stop()
                print(f"stepwise: {reason}", file=sys.stderr, flush=True)
                self.stop.deliver()  # end as the signal would have: its exit status, its handler
                raise Stopped(reason)  # a handler that let the process live: the run still ends
            summary = self._summary(status)
            if reason:
                summary["reason"] = reason
            write_json(self.run_dir / "summary.json", summary)
            if status == "finished":
                self._keep_policy()
            self.log.close(summary)
            if self.stop.signum:  # it came after the last step: the run is done, the signal still ends us
                self.stop.deliver()
        if status == "failed":
            raise TrainingError(reason)
        return summary

    def _run_stage(self, si: int) -> None:
        cfg, st = self.cfg, self.state
        name, stage = self.stages[si]
        reward = self.stage_rewards[si]
        dt = self.stage_envs[si].control_timestep
        tasks, own = self.stage_tasks[si], self.own_tasks[si]
        env = make_vec_env(self.stage_envs[si], cfg.sim, seed=cfg.seed * 1000 + si, tasks=[t.env for t in tasks])
        n = env.num_envs
        promo = Promotion(stage)
        name_, options = stage_sampler(stage, f"curriculum.stages.{name}")
        sampler = SAMPLERS[name_]([t.name for t in tasks[:own]], [t.weight for t in tasks[:own]], **options)
        draw_rng = np.random.default_rng([cfg.seed, si, 29])
        env.draw_tasks = lambda ids: self._draw(ids, sampler, draw_rng, stage.rehearse, own, len(tasks))
        scores = None if not sampler.uses_scores else EpisodeScores(
            n, self.stage_envs[si].max_steps, sampler.gamma, sampler.gae_lambda)
        away = self.away if self.learned[si] else None  # the away learner plays this stage's defenders
        saved = self.saved if self.kinds[si][0] == "saved" else None  # or a finished run's, frozen
        if self.resume_point is not None:
            ck, self.resume_point = self.resume_point, None
            env.load_state_dict(ck["env"])
            obs, acc, length = ck["obs"], ck["acc"], ck["length"]
            away_obs, away_acc = ck.get("away_obs"), ck.get("away_acc", np.zeros(n))
            promo.load_state_dict(ck["promotion"])
            if "sampler" in ck:  # checkpoints from before task samplers had one task
                sampler.load_state_dict(ck["sampler"])
                draw_rng.bit_generator.state = ck["draw_rng"]
            if scores is not None:
                scores.load_state_dict(ck["scores"])
        else:
            self._curriculum_row(si, name, stage, sampler)
            obs = env.reset()
            if cfg.sim.stagger:  # each first episode starts at a random point of its time limit
                steps = self.stage_envs[si].max_steps
                obs = env.stagger(np.random.default_rng([cfg.seed, si, 23]).integers(0, steps, n))
            self.agent.start_stage(n, self.stage_envs[si].max_steps,
                                   reset_optimizer=si > 0 and cfg.curriculum.reset_optimizer)
            away_obs, away_acc = env.away_obs, np.zeros(n)
            if away is not None:
                away.agent.start_stage(n, self.stage_envs[si].max_steps, reset_optimizer=False)
                away.start_stage(n)
            acc = np.zeros((n, len(reward.names)))
            length = np.zeros(n, int)  # control steps of each environment's running episode
            st.setdefault("stage_start", {})[name] = st["episodes"] + 1
            what = f"tasks {', '.join(t.name for t in tasks[:own])}" if stage.tasks else f"env {dict(stage.env)}"
            self.progress.message(f"stage {si} '{name}': {what}"
                                  + (f", rehearsing {stage.rehearse:.0%}" if stage.rehearse else ""))
        promo.before = st["stage_start"][name] - 1  # the run's episodes before the stage (total_episodes)
        rate_t0, rate_steps = time.time(), 0
        next_checkpoint = (st["episodes"] // cfg.checkpoint_every + 1) * cfg.checkpoint_every
        promoted, stop_steps = None, 0
        while promoted is None:
            learns = away is None or away.learns("attackers")  # with scripted defenders the attackers always learn
            actions = self.agent.act(obs) if learns else away.play("attackers", obs)
            values = None if scores is None else self.agent.values(obs)
            if away is not None:
                away_actions = away.act(away_obs)
                next_obs, ev, final_obs = env.step(actions, away_actions)
            elif saved is not None:
                next_obs, ev, final_obs = env.step(actions, saved.policy(away_obs, greedy=False, rng=self.saved_rng))
            else:
                next_obs, ev, final_obs = env.step(actions)
            per_term = reward(ev)
            st["env_steps"] += n
            st["sim_seconds"] += n * dt
            update = None if not learns else self.agent.record(Transition(obs, actions, per_term.sum(1), ev.terminated,
                                                                          ev.timeout, final_obs))
            away_update = None
            if away is not None:
                away_reward = self.away_reward(reward.extrinsic(per_term), ev)
                valid = None if self.learned_tasks[si].all() else self.learned_tasks[si][ev.task]
                away_update = away.record(away_obs, away_actions, away_reward, ev, env.away_final_obs, valid)
                away_acc += away_reward
                away_obs = env.away_obs
            elif saved is not None:  # their return, as the away learner's would be
                away_acc += self.away_reward(reward.extrinsic(per_term), ev)
                away_obs = env.away_obs
            # both teams' updates, side by side when both are due (simultaneous self-play)
            stats, away_stats = updates_side_by_side([(self.agent, update), (away and away.agent, away_update)])
            acc += per_term
            if scores is not None:
                scores.record(length, values, per_term.sum(1))
            obs = next_obs
            rate_steps += n
            length += 1
            eval_due, ended = False, 0
            for i in np.flatnonzero(ev.done):
                st["episodes"] += 1
                ended += 1
                task, success = int(ev.task[i]), bool(ev.success[i])
                score = None if scores is None else scores.finish(  # bootstrapped if cut by the time limit
                    i, int(length[i]), 0.0 if ev.terminated[i] else float(self.agent.values(final_obs[i:i + 1])[0]))
                if not self.external:
                    who = None
                elif away is None:  # scripted or saved defenders in a self-play run
                    who = ("attackers", self.labels[si][task], away_acc[i] if self.learned_tasks[si][task] else 0.0)
                elif self.learned_tasks[si][task]:
                    who = (*away.playing(i), away_acc[i])
                    away.episode_ended(i, success)
                else:  # a mixture's task of scripted defenders: no rated game, no defenders' return
                    who = (away.playing(i)[0], self.labels[si][task], 0.0)
                    away.episode_ended(i, success, learned=False)
                self._write_row(si, name, promo.count + 1, ev, i, acc[i], reward, int(length[i]), tasks[task].name, who)
                acc[i], length[i], away_acc[i] = 0.0, 0, 0.0
                promoted = promo.add(success, own=task < own)
                if task < own and sampler.observe(task, success, score):
                    self._curriculum_row(si, name, stage, sampler)
                if si == len(self.stages) - 1 and task < own:
                    st["final_window"] = (st["final_window"] + [success])[-stage.window:]
                if cfg.eval.every and st["episodes"] % cfg.eval.every == 0:
                    eval_due = True
                if promoted:
                    break
            self._check(stats)  # after the rows, so an update's row counts this step's episodes
            self._check(away_stats, away=True)
            if away is not None:
                self._swap(away.episodes_done(ended), n, self.stage_envs[si].max_steps)
            if promoted:
                self._check(self.agent.end_stage())
                if away is not None:
                    self._check(away.agent.end_stage(), away=True)
                    self._ratings()
            if eval_due:
                self._evaluate(si, name, promo.count)
            stop_steps += bool(self.stop.signum)
            # a stop waits (a rollout at most) for the learners' updates, so its checkpoint holds
            # no partial rollout: smaller, where a checkpoint travels (results.publish --resumable)
            stopping = bool(self.stop.signum) and (promoted is not None or not hasattr(env, "state_dict")
                                                   or stop_steps > STOP_WAIT or not self._mid_rollout(learns, away))
            if promoted:
                st["stage_log"].append({"name": name, "index": si, "first_episode": st["stage_start"][name],
                                        "last_episode": st["episodes"], "episodes": promo.count,
                                        "promoted_by": promoted, "final_success_rate": promo.success_rate()})
                write_json(self.run_dir / "stages.json", st["stage_log"])
                st["stage"] = si + 1
                self.progress.message(f"stage '{name}' ended after {promo.count} episodes: rule "
                                      f"'{promoted}' (success {promo.success_rate():.1%} over the window)")
                self._checkpoint(None, None, None, None, None)
            elif st["episodes"] >= next_checkpoint or stopping:
                self._checkpoint(env, obs, acc, length, promo, sampler, draw_rng, scores, (away_obs, away_acc))
                next_checkpoint += cfg.checkpoint_every  # a stop's checkpoint ends the run: no next one
            if stopping:
                self._stopped(env)
            self.progress.update(name, st["episodes"], promo.success_rate(),
                                 rate_steps / max(time.time() - rate_t0, 1e-9))
        env.close()

    def _mid_rollout(self, learns: bool, away) -> bool:
        """Is a learner that records this stage's steps inside a fixed-length rollout?"""
        return bool(learns and self.agent.mid_rollout()) or bool(
            away is not None and away.learns("defenders") and away.agent.mid_rollout())

    def _stopped(self, env) -> None:
        where = (f"its checkpoint at episode {self.state['episodes']}" if hasattr(env, "state_dict")
                 else "its last stage boundary (sim=composer environments are not checkpointed)")
        raise Stopped(f"stopped by {self.stop.name} at episode {self.state['episodes']}; "
                      f"python run.py resume={self.run_dir} (or the same multirun command) continues from {where}")

    @staticmethod
    def _draw(ids, sampler, rng, rehearse, own, total):
        """Each resetting environment's next task: with probability `rehearse` an earlier stage's
        (uniformly), else one of the stage's own by the sampler's weights. A stage of one task
        and no rehearsal draws nothing, so its runs are those of before task samplers."""
        if own == total == 1:
            return np.zeros(len(ids), int)
        tasks = rng.choice(own, size=len(ids), p=sampler.probabilities())
        if rehearse > 0:
            back = rng.random(len(ids)) < rehearse
            tasks = np.where(back, own + rng.integers(0, total - own, len(ids)), tasks)
        return tasks

    def _curriculum_row(self, si, name, stage, sampler) -> None:
        """A curriculum.csv row: the stage's task weights now (at its start and at each recomputation)."""
        st = self.state
        st["curriculum_rows"] = st.get("curriculum_rows", 0) + 1
        row = {"row": st["curriculum_rows"], "episode": st["episodes"], "stage": si, "stage_name": name,
               "sampler": sampler.name, "rehearse": stage.rehearse, **sampler.columns()}
        self.curriculum.write(row)
        self.log.curriculum(row)

    def _swap(self, team, n, max_steps) -> None:
        """opponent.schedule=alternate: `team` learns from now on; the other stops (it learns from
        what is complete, if its agent does) and the new learner starts on fresh data."""
        if team is None:
            return
        start, stop = (self.agent, self.away.agent) if team == "attackers" else (self.away.agent, self.agent)
        self._check(stop.end_stage(), away=stop is self.away.agent)
        start.start_stage(n, max_steps, reset_optimizer=False)
        self.progress.message(f"episode {self.state['episodes']}: the {team} learn, the others play frozen")

    def _write_row(self, si, name, stage_episode, ev, i, acc_i, reward, length, task, away=None) -> None:
        st = self.state
        k = int(ev.task[i])
        per_term = dict(zip(reward.names, acc_i))
        extrinsic, shaping = reward.split(acc_i, k)
        row = {"episode": st["episodes"], "stage": si, "stage_name": name, "stage_episode": stage_episode,
               "task": task, "env_steps": st["env_steps"], "length": length,
               "success": int(ev.success[i]), "return": float(acc_i.sum()), "extrinsic": float(extrinsic),
               "shaping": float(shaping), "touched_0": int(ev.touched[i, 0]), "touched_1": int(ev.touched[i, 1]),
               "goal": int(ev.goal[i]), "own_goal": int(ev.own_goal[i]), "ball_out": int(ev.ball_out[i]),
               "timeout": int(ev.timeout[i]), "sim_seconds": round(st["sim_seconds"], 3),
               "wall_seconds": round(time.time() - self.t0, 3)}
        if away is not None:  # opponent=learn runs: who attacked and defended, and the defenders' return
            row["attackers"], row["opponent"], row["away_return"] = away[0], away[1], float(away[2])
        for t in self.terms:
            row[f"r_{t}"] = float(per_term.get(t, 0.0))
        self.metrics.write(row)
        self.log.episode(row)

    def _check(self, stats, away: bool = False) -> None:
        """After an update (stats not None): log it; stop on a non-finite loss or parameter.
        away: the away learner's update (away_updates.csv)."""
        if stats is None:
            return
        st = self.state
        key = "away_updates" if away else "updates"
        st[key] = st.get(key, 0) + 1
        row = {"update": st[key], "episode": st["episodes"], "env_steps": st["env_steps"], **stats}
        if away:
            self.away_updates.write(row)
        else:
            self.updates.write(row)
            self.log.update(row)
        agent = self.away.agent if away else self.agent
        bad = {k: v for k, v in stats.items() if k.endswith("loss") and not np.isfinite(v)}
        if bad or not agent.finite():
            losses = ", ".join(f"{k} {v}" for k, v in stats.items() if k.endswith("loss"))
            raise TrainingError(f"NaN in the {'away ' if away else ''}learner at episode {self.state['episodes']} ({losses}); "
                                f"the last good checkpoint is {self.run_dir / 'checkpoints/last.pt'}")
        if self.away is not None:  # a good update: the pools may take a snapshot of it
            self.away.updated("defenders" if away else "attackers")

    def _evaluate(self, si: int, name: str, stage_episodes: int) -> None:
        """N episodes on the final stage's scenario (on each eval.opponents member), from fresh environments."""
        cfg, st = self.cfg, self.state
        k = st["evals"]
        members = {}
        for member, env in self.panel:  # every member from the same start positions (paired)
            members[member] = play_episodes(self.agent, env, cfg.sim, cfg.eval.episodes,
                                            10_000_019 + cfg.seed * 1000 + k, cfg.eval.greedy,
                                            np.random.default_rng([cfg.seed, k, 17]), self.eval_reward,
                                            away=self.eval_away)
        success, ret, length = (np.mean([m[j].mean() for m in members.values()]) for j in range(3))
        final = si == len(self.stages) - 1
        rate = float(success.mean())
        st["evals"] += 1
        st["last_eval"] = rate
        st["recent_evals"] = (st.get("recent_evals", []) + [rate])[-cfg.eval.final_evals:]
        # recorded at its scheduled episode k * eval.every: environments that end in the same step
        # can carry the count a few episodes past it, and seeds should share one x grid
        scheduled = cfg.eval.every * (st["episodes"] // cfg.eval.every)
        late = st["episodes"] - scheduled
        row = {"eval": k, "episode": scheduled, "stage": si, "stage_name": name,
               "final_stage_episode": max(stage_episodes - late, 0) if final else 0, "env_steps": st["env_steps"],
               "sim_seconds": round(st["sim_seconds"], 3),
               "success_rate": rate, "mean_return": float(ret), "mean_length": float(length)}
        for member, (m_success, m_ret, m_length) in members.items():
            if member is not None:
                row.update({f"success_{member}": float(m_success.mean()), f"return_{member}": float(m_ret.mean()),
                            f"length_{member}": float(m_length.mean())})
        if self.away is not None:
            row.update(self.away.ratings_row())
            self._ratings()
        for j, (anchor, attackers) in enumerate(self.anchors):  # the defender learner against fixed attackers
            a_success = play_episodes(attackers, self.eval_task.env, cfg.sim, cfg.eval.episodes,
                                      10_000_019 + cfg.seed * 1000 + k, cfg.eval.greedy,
                                      np.random.default_rng([cfg.seed, k, 19, j]), away=self.away.agent)[0]
            row[f"defended_{anchor}"] = 1.0 - float(a_success.mean())
        self.evals.write(row)
        self.log.evaluation(row)
        self.evals.flush()
        if self.report is not None:  # at the scheduled point, the same steps in every trial; the pruner
            # is asked in the final stage before the run's last evaluation (after it, a cut saves nothing)
            self.report(scheduled, rate, final and scheduled < self.planned)

    def _checkpoint(self, env, obs, acc, length, promo, sampler=None, draw_rng=None, scores=None, away=None) -> None:
        """Everything the loop needs to go on exactly; env None at a stage boundary. Composer
        environments cannot be saved, so their runs resume only from stage boundaries."""
        for log in self._csvs():
            log.flush()
        self.log.flush()  # a view's buffered rows out before the checkpoint that accounts for them
        self.state["wall"] = time.time() - self.t0
        checkpoints.save(self.run_dir, {
            "progress": self.state, "agent": self.agent.state_dict(), "layout": self.layout,
            "config": self.config, "config_digest": self.digest,
            "env": env.state_dict() if hasattr(env, "state_dict") else None,
            "obs": obs, "acc": acc, "length": length, "promotion": None if promo is None else promo.state_dict(),
            "mid_stage": env is not None,
            **({} if self.away is None else {"away": self.away.state_dict()}),
            **({} if self.saved is None else {"saved_rng": self.saved_rng.bit_generator.state}),
            **({} if away is None or away[0] is None else {"away_obs": away[0], "away_acc": away[1]}),
            **({} if sampler is None else {
                "sampler": sampler.state_dict(), "draw_rng": draw_rng.bit_generator.state}),
            **({} if scores is None else {"scores": scores.state_dict()})})
        if self.away is not None:
            self.away.prune()

    def _keep_policy(self) -> None:
        """A finished run's last checkpoint (its last stage's end, which is where the learners are
        now) keeps what plays and drops what only training goes on from: 1.24 MB -> 0.23 MB for PPO
        on Env 3, so finished policies travel (results.publish --resumable) for cross-play,
        anchors, probes and replays. A failed run keeps its last good checkpoint whole."""
        if not (self.run_dir / checkpoints.CHECKPOINT).exists():
            return
        checkpoints.save(self.run_dir, checkpoints.policies(checkpoints.load(self.run_dir), self.agent,
                                                            None if self.away is None else self.away.agent))

    def _ratings(self) -> None:
        """ratings.csv: every rated player's Elo now."""
        rows = self.away.elo.rows(self.state["episodes"])
        for row in rows:
            self.ratings.write(row)
        self.state["ratings_rows"] = self.state.get("ratings_rows", 0) + len(rows)

    def _csvs(self) -> list:
        return [self.metrics, self.evals, self.updates, self.curriculum] + [self.away_updates, self.ratings] * (self.away is not None)

    def _final_rate(self) -> float:
        window = self.state["final_window"]
        return float(np.mean(window)) if window else 0.0

    def objective(self) -> float:
        use_eval = self.cfg.objective == "eval" or (self.cfg.objective == "auto" and self.cfg.eval.every > 0)
        if use_eval and self.state["last_eval"] is not None:  # a checkpoint from before final_evals has only it
            return float(np.mean(self.state.get("recent_evals") or [self.state["last_eval"]]))
        return self._final_rate()

    def _summary(self, status: str) -> dict:
        st = self.state
        return {"status": status, "objective": self.objective(),
                "final_success_rate": self._final_rate(),
                "last_eval_success_rate": st["last_eval"], "episodes": st["episodes"],
                "env_steps": st["env_steps"], "sim_seconds": round(st["sim_seconds"], 3),
                "wall_seconds": round(time.time() - self.t0, 2),
                "stages": st["stage_log"], "seed": self.cfg.seed, "config_digest": self.digest,
                "provenance": provenance.brief(self.provenance)}


def _flat(tree, prefix: str = "") -> dict:
    """Nested config -> {"a.b": value} (lists as text), for hparams."""
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = str(v) if isinstance(v, list) or v is None else v
    return out
