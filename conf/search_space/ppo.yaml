# @package _global_
# PPO's own settings on Env 3's first stage (0 defenders) with the paper's shaping, at the size
# of the learnability target (>= 0.8 evaluated success within 5000 episodes; task/ppo.yaml): what
# search=ppo (median pruner) and search=ppo_hyperband share; each preset names its whole pruner.
# Change a space with a plain override, e.g. 'agent.lr=tag(log,interval(1e-4,1e-3))'.
defaults:
  - /search_space/task: ppo
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    n_trials: 40
    params:
      agent.lr: tag(log, interval(1e-4, 1e-3))
      agent.epochs: choice(4, 8, 12)
      agent.minibatches: choice(4, 8, 16)
      agent.ent_coef: choice(0.0, 0.003, 0.01)
      agent.gamma: choice(0.98, 0.99, 0.995)
      agent.gae_lambda: choice(0.9, 0.95, 0.98)
      agent.init_std: interval(0.3, 1.0)
      agent.min_std: choice(0.0, 0.1, 0.2)
      agent.squash: choice(tanh, clip)
      agent.clip_value: choice(true, false)
      agent.bootstrap_truncated: choice(true, false)
