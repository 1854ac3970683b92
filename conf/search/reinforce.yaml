# @package _global_
# Tune what the paper leaves unstated about REINFORCE (step size, optimiser, episodes per
# update, advantage normalisation, action noise) on Env 3's first stage (0 defenders):
#   python run.py -m search=reinforce hydra.sweeper.workers=2 sim.nthread=1
# Change a space with a plain override, e.g. 'agent.policy_lr=tag(log,interval(1e-4,1e-2))'.
defaults:
  - override /hydra/sweeper: optuna
  - override /curriculum: single

curriculum:
  stages:
    train:
      episodes: 1500
      env: {defenders: 0}
eval:
  every: 500
  episodes: 64

hydra:
  sweeper:
    study_name: reinforce
    n_trials: 12
    pruner:
      name: median
      options: {n_startup_trials: 4, n_warmup_steps: 1000}
    params:
      agent.policy_lr: tag(log, interval(1e-5, 3e-3))
      agent.policy_optimizer: choice(rmsprop, adam)
      agent.episodes_per_update: choice(1, 4, 16)
      agent.normalize_advantage: choice(true, false)
      agent.init_std: interval(0.3, 1.2)
