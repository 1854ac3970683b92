# @package _global_
# Tune PPO and the progress shaping on Env 3's first stage (0 defenders), with pruning:
#   python run.py -m search=ppo hydra.sweeper.workers=2 sim.nthread=1
# Change a space with a plain override, e.g. 'agent.lr=tag(log,interval(1e-4,1e-3))'.
defaults:
  - override /hydra/sweeper: optuna
  - override /curriculum: single
  - override /agent: ppo
  - override /reward: progress

curriculum:
  stages:
    train:
      episodes: 2000
      env: {defenders: 0}
eval:
  every: 500
  episodes: 64

hydra:
  sweeper:
    study_name: ppo
    n_trials: 16
    pruner:
      name: median
      options: {n_startup_trials: 4, n_warmup_steps: 1000}
    params:
      env.control_timestep: choice(0.05, 0.1)
      agent.ent_coef: choice(0.0, 0.005, 0.01, 0.02)
      agent.epochs: choice(2, 4, 8)
      agent.lr: tag(log, interval(1e-4, 1e-3))
      agent.gamma: choice(0.98, 0.99, 0.995)
      reward.terms.ball_progress.weight: interval(0, 2)
      reward.terms.ball_approach.weight: interval(0, 2)
