# @package _global_
# Tune how long the first two stages of the three_stage curriculum last; the final stage
# keeps its length, so every trial is judged on the same final-task budget.
# python run.py -m search=stage_lengths
defaults:
  - override /curriculum: three_stage
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    study_name: stage_lengths
    n_trials: 20
    pruner:
      name: median
      options: {n_startup_trials: 4, n_warmup_steps: 1000}
    params:
      curriculum.stages.no_defenders.episodes: range(1000, 10001, 1000)
      curriculum.stages.one_defender.episodes: range(1000, 10001, 1000)
