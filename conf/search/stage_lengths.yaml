# @package _global_
# How to split a fixed budget (15000 episodes: curriculum=three_stage_budget) between the 0-, 1-
# and 2-defender stages, and when to promote: each of the first two stages ends at its success
# threshold or at its cap, and the final stage fills the rest of the budget, so every trial
# plays 15000 episodes and is judged on the final task's evaluations:
#   python run.py -m search=stage_lengths hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - override /curriculum: three_stage_budget
  - override /agent: ppo
  - override /reward: shaped
  - override /hydra/sweeper: optuna

eval:
  every: 500
  episodes: 32

hydra:
  sweeper:
    study_name: stage_lengths
    n_trials: 40
    pruner:
      name: median
      options: {n_startup_trials: 6, n_warmup_steps: 5000}
    params:               # caps sum to at most 14000: the final stage always keeps >= 1000
      curriculum.stages.no_defenders.max_episodes: range(500, 7001, 500)
      curriculum.stages.one_defender.max_episodes: range(500, 7001, 500)
      curriculum.stages.no_defenders.threshold: interval(0.1, 0.9)
      curriculum.stages.one_defender.threshold: interval(0.1, 0.9)
