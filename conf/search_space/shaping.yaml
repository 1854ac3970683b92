# @package _global_
# The shaping magnitudes on Environment 2 (search_space/task/shaping.yaml: PPO, 5000 episodes a
# trial): the paper's touch rewards, the goal's weight and the progress terms' weights of
# reward=progress; what search=shaping (median pruner) and search=shaping_percentile share, each
# preset naming its whole pruner. Search spaces are Hydra's override grammar: interval(a,b) float,
# range(a,b,step) int, choice(a,b) categorical, tag(log, ...) log scale. Override one on the
# command line, e.g. 'reward.terms.first_touch.weight=interval(0,5)' (a plain override replaces
# the preset's space).
defaults:
  - /search_space/task: shaping
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    n_trials: 40
    params:
      reward.terms.first_touch.weight: interval(0, 3)
      reward.terms.second_touch.weight: interval(0, 3)
      reward.terms.goal_after_all_touched.weight: tag(log, interval(1, 100))
      reward.terms.ball_approach.weight: interval(0, 3)
      reward.terms.ball_progress.weight: interval(0, 3)
