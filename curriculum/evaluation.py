"""Evaluation episodes: a policy played on one scenario from fresh environments, one episode
each, and the policy of a saved run loaded to play them (run.py's evaluations, results.probe,
replay.py)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from envs import make_vec_env


def play_episodes(agent, env_cfg, sim, episodes: int, seed: int, greedy: bool, rng, reward=None, away=None):
    """`episodes` environments, one episode each: (success, return, length), arrays of that length.
    `reward` (optional) scores each step's events; without it the returns are 0. `away`: the
    agent that plays learned defenders (opponent `learn`), acting as the attackers' agent does."""
    env = make_vec_env(env_cfg, dataclasses.replace(sim, num_envs=episodes), seed=seed)
    obs = env.reset()
    if env.learned and away is None:
        raise ValueError("the scenario's defenders are learned (opponent 'learn'): give the away agent")
    done = np.zeros(env.num_envs, bool)
    success, ret, length = np.zeros_like(done), np.zeros(env.num_envs), np.zeros(env.num_envs)
    while not done.all():
        actions = agent.policy(obs, greedy=greedy, rng=rng)
        if env.learned:
            obs, ev, _ = env.step(actions, away.policy(env.away_obs, greedy=greedy, rng=rng))
        else:
            obs, ev, _ = env.step(actions)
        live = ~done
        if reward is not None:
            ret[live] += reward(ev).sum(1)[live]
        length[live] += 1
        success |= ev.success & live
        done |= ev.done
    env.close()
    return success, ret, length


PANEL_KEYS = ("name", "opponents", "opponent_speed")


def final_task(cfg):
    """The task evaluation plays: the final stage's last task (curriculum/stages.py)."""
    from curriculum.stages import scaled_stages, stage_tasks
    name, last = scaled_stages(cfg.curriculum)[-1]
    return stage_tasks(cfg.env, last, name)[-1]


def panel(cfg) -> list:
    """(label, env) per member of eval.opponents: the final task with that member's defenders,
    or [] without a panel. ConfigError names the first bad entry."""
    from config_error import ConfigError
    from opponents import label, resolve
    if not cfg.eval.opponents:
        return []
    env, out = final_task(cfg).env, []
    for k, entry in enumerate(cfg.eval.opponents):
        where = f"eval.opponents[{k}]"
        entry = dict(entry.items()) if hasattr(entry, "items") else {"opponents": entry}
        unknown = sorted(set(entry) - set(PANEL_KEYS))
        if unknown:
            raise ConfigError(f"{where}.{unknown[0]}: unknown panel key; allowed: {', '.join(PANEL_KEYS)}")
        member = dataclasses.replace(env, opponents=entry.get("opponents", "still"),
                                     opponent_speed=entry.get("opponent_speed", 1.0))
        slots = resolve(member.opponents, member.opponent_speed, member.defenders, member.max_defenders, where)
        if any(slot.learned for slot in slots):
            raise ConfigError(f"{where}: 'learn' in the panel; its members are scripted, opponents that do not "
                              "change while the attackers learn (a run's own learned defenders play its final task)")
        name = str(entry.get("name") or label(slots))
        if name in [n for n, _ in out]:
            raise ConfigError(f"{where}: a second member named {name!r}; give it another `name`")
        out.append((name, member))
    return out


def saved_run_config(run_dir: Path):
    """A run directory's validated config; RunDirError when there is no such directory."""
    from curriculum.experiment import saved_config, validate
    from curriculum.run_dir import RunDirError
    if not run_dir.is_dir():
        raise RunDirError(f"{run_dir}: no such run directory")
    return validate(saved_config(run_dir, str(run_dir)))


def _last_checkpoint(run_dir: Path, cfg, hint: str = "") -> dict:
    """run_dir's checkpoints/last.pt, read and checked against its config's observation layout."""
    from curriculum.checkpoint import CHECKPOINT, layout_of, read as read_checkpoint
    from curriculum.run_dir import RunDirError
    if not (run_dir / CHECKPOINT).exists():
        raise RunDirError(f"{run_dir}: no {CHECKPOINT} (a published run has none: use the study's own run "
                          f"directories, or results.restore a study published --resumable{hint})")
    return read_checkpoint(run_dir / CHECKPOINT, str(run_dir), layout_of(cfg.env.max_defenders, cfg.env.history_obs))


def saved_policy(run_dir: Path, checkpoint: Path = None, defenders: int = None, opponents=None,
                 opponent_speed: float = None):
    """A run's config, the env its evaluations play (the final stage's last task, or with
    `defenders`, `opponents`, `opponent_speed` in its place) and its agent with the weights of
    `checkpoint` (default checkpoints/last.pt).
    Bad input raises RunDirError or ConfigError with one line."""
    from agents import make_agent
    from config_error import ConfigError
    from curriculum.checkpoint import layout_of, read as read_checkpoint
    from curriculum.stages import stage_tasks
    from envs import layout
    from opponents import resolve

    run_dir = Path(run_dir)
    cfg = saved_run_config(run_dir)
    if checkpoint is None:
        state = _last_checkpoint(run_dir, cfg, ", or give a checkpoint")
    else:
        state = read_checkpoint(Path(checkpoint), f"--checkpoint {checkpoint}",
                                layout_of(cfg.env.max_defenders, cfg.env.history_obs))
    name, last = list(cfg.curriculum.stages.items())[-1]
    env = stage_tasks(cfg.env, last, name)[-1].env
    if defenders is not None:
        if not 0 <= defenders <= env.max_defenders:
            raise ConfigError(f"--defenders {defenders}: allowed 0..{env.max_defenders}")
        env.defenders = defenders
    if opponents is not None or opponent_speed is not None:
        env.opponents = env.opponents if opponents is None else opponents
        env.opponent_speed = env.opponent_speed if opponent_speed is None else opponent_speed
        resolve(env.opponents, env.opponent_speed, env.defenders, env.max_defenders, "--opponents/--opponent-speed: env")
    if any(slot.learned for slot in resolve(env.opponents, env.opponent_speed, env.defenders, env.max_defenders)):
        raise ConfigError(f"{run_dir}: its final task's defenders are learned (opponent 'learn'), and this plays "
                          "the attackers alone; give scripted defenders (--opponents, e.g. '[keeper, chase]')")
    agent = make_agent(cfg.agent, layout.obs_dim(env.max_defenders, env.history_obs), cfg.sim.num_envs,
                       seed=cfg.seed, obs_spec=layout.spec(env.max_defenders, env.history_obs))
    agent.load_state_dict(state["agent"])
    return cfg, env, agent


NO_LEARNED = "no stage of its curriculum has learned defenders (opponent 'learn')"


def learned_defenders(cfg) -> int:
    """How many defenders a run's away learner plays at most (0: its defenders never learn)."""
    from curriculum.stages import learned_counts
    return max(learned_counts(cfg.curriculum, cfg.env))


def saved_defenders(run_dir: Path):
    """A finished self-play run's defenders: (its config, how many defenders its away learner
    plays, the away agent with its last weights). RunDirError or ConfigError with one line."""
    from agents import make_agent
    from config_error import ConfigError
    from curriculum.away import away_agent_config
    from curriculum.run_dir import RunDirError
    from envs import layout

    run_dir = Path(run_dir)
    cfg = saved_run_config(run_dir)
    count = learned_defenders(cfg)
    if not count:
        raise ConfigError(f"{run_dir}: {NO_LEARNED}")
    state = _last_checkpoint(run_dir, cfg)
    if "away" not in state:
        raise RunDirError(f"{run_dir}: its checkpoint holds no away learner")
    spec = layout.away_spec(cfg.env.history_obs)
    agent = make_agent(away_agent_config(cfg.agent, cfg.opponent.agent), spec.dim, cfg.sim.num_envs,
                       num_attackers=count, seed=cfg.seed, obs_spec=spec)
    agent.load_state_dict(state["away"]["agent"])
    return cfg, count, agent
