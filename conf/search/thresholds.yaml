# @package _global_
# Tune the threshold curriculum's promotion rule: the success level, its window and the
# episodes a stage lasts at least. python run.py -m search=thresholds
defaults:
  - override /curriculum: threshold
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    study_name: thresholds
    n_trials: 20
    pruner:
      name: median
      options: {n_startup_trials: 4, n_warmup_steps: 1000}
    params:
      curriculum.stages.no_defenders.threshold: interval(0.2, 0.8)
      curriculum.stages.one_defender.threshold: interval(0.2, 0.8)
      curriculum.stages.no_defenders.min_episodes: range(0, 4001, 500)
      curriculum.stages.one_defender.min_episodes: range(0, 4001, 500)
      curriculum.stages.no_defenders.window: choice(100, 200, 400)
      curriculum.stages.one_defender.window: choice(100, 200, 400)
