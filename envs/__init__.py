"""Soccer scenarios on dm_control: build, step, observe, emit events.

make_vec_env(env_cfg, sim_cfg, seed) gives N environments behind one interface:
reset() -> obs (N, 2, D); step(actions (N, 2, 3)) -> obs, envs.events.Events, final_obs
(the observation an ended episode finished on; obs already holds the reset one).
"""
from envs.config import EnvConfig, SimConfig, validate_env, validate_sim


def make_vec_env(env_cfg: EnvConfig, sim_cfg: SimConfig, seed: int):
    validate_env(env_cfg)
    validate_sim(sim_cfg)
    if sim_cfg.backend == "composer":
        from envs.composer_backend import ComposerVecEnv
        return ComposerVecEnv(env_cfg, sim_cfg.num_envs, seed)
    from envs.batch_backend import BatchVecEnv
    return BatchVecEnv(env_cfg, sim_cfg.num_envs, seed, nthread=sim_cfg.nthread)
