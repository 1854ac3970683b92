# @package _global_
# The stage-length search without its pruner: what search=stage_lengths (percentile pruner) and
# search=stage_lengths_hyperband share. A pruner's options are a dict Hydra merges key by key,
# so each preset names its whole pruner and neither inherits the other's.
# How to split a fixed budget (15000 episodes: curriculum=three_stage_budget, task/stage_lengths.yaml)
# between the 0-, 1- and 2-defender stages, and when to promote: each of the first two stages
# ends at its success threshold or at its cap, and the final stage fills the rest of the budget,
# so every trial plays 15000 episodes and is judged on the final task's evaluations.
defaults:
  - /search_space/task: stage_lengths
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    n_trials: 40
    params:               # caps sum to at most 14000: the final stage always keeps >= 1000
      curriculum.stages.no_defenders.max_episodes: range(500, 7001, 500)
      curriculum.stages.one_defender.max_episodes: range(500, 7001, 500)
      curriculum.stages.no_defenders.threshold: interval(0.1, 0.9)
      curriculum.stages.one_defender.threshold: interval(0.1, 0.9)
