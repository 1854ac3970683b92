# @package _global_
# Tune the shaping magnitudes: python run.py -m search=shaping [hydra.sweeper.n_trials=...]
# Search spaces are Hydra's override grammar: interval(a,b) float, range(a,b,step) int,
# choice(a,b) categorical, tag(log, ...) log scale. Override one on the command line,
# e.g. 'reward.terms.first_touch.weight=interval(0,5)' (a plain override replaces the preset's space).
defaults:
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    study_name: shaping
    n_trials: 20
    pruner:
      name: median
      options: {n_startup_trials: 4, n_warmup_steps: 1000}
    params:
      reward.terms.first_touch.weight: interval(0, 3)
      reward.terms.second_touch.weight: interval(0, 3)
      reward.terms.goal_after_all_touched.weight: tag(log, interval(1, 100))
