"""Soccer scenarios on dm_control: build, step, observe, emit events.

make_vec_env(env_cfg, sim_cfg, seed) gives N environments behind one interface:
reset() -> obs (N, 2, D); step(actions (N, 2, 3)) -> obs, envs.events.Events, final_obs
(the observation an ended episode finished on; obs already holds the reset one).

With `tasks` (several EnvConfigs that differ only in envs.config.TASK_KEYS) every
environment plays one of them per episode: `env.draw_tasks(ids)` (set by the caller;
task 0 if unset) picks the task of each environment at its reset, and Events.task says
which task each step's episode plays.
"""
from typing import List, Optional

from envs.config import EnvConfig, SimConfig, model_config, validate_env, validate_sim


def make_vec_env(env_cfg: EnvConfig, sim_cfg: SimConfig, seed: int, tasks: Optional[List[EnvConfig]] = None):
    tasks = [validate_env(t) for t in (tasks or [env_cfg])]
    env_cfg = model_config(tasks)
    validate_sim(sim_cfg)
    if sim_cfg.backend == "composer":
        from envs.composer_backend import ComposerVecEnv
        return ComposerVecEnv(env_cfg, sim_cfg.num_envs, seed, tasks=tasks)
    from envs.batch_backend import BatchVecEnv
    return BatchVecEnv(env_cfg, sim_cfg.num_envs, seed, nthread=sim_cfg.nthread, tasks=tasks)
