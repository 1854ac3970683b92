# @package _global_
# Tune the shaping magnitudes on Environment 2 (search_space/task/shaping.yaml: PPO, 5000
# episodes a trial): the paper's touch rewards, the goal's weight and the progress terms'
# weights of reward=progress, pruned by the median rule on the evaluations:
#   python run.py -m search=shaping hydra.sweeper.workers=2 sim.nthread=1 progress=false
# Search spaces are Hydra's override grammar: interval(a,b) float, range(a,b,step) int,
# choice(a,b) categorical, tag(log, ...) log scale. Override one on the command line,
# e.g. 'reward.terms.first_touch.weight=interval(0,5)' (a plain override replaces the preset's space).
# Validate the best on fresh seeds at 10000 episodes (the search runs seed 0): +experiment=validate_shaping_env2.
defaults:
  - /search_space/task: shaping
  - override /hydra/sweeper: optuna

hydra:
  sweeper:
    study_name: shaping
    n_trials: 40
    pruner:
      name: median
      options: {n_startup_trials: 6, n_warmup_steps: 1500}
    params:
      reward.terms.first_touch.weight: interval(0, 3)
      reward.terms.second_touch.weight: interval(0, 3)
      reward.terms.goal_after_all_touched.weight: tag(log, interval(1, 100))
      reward.terms.ball_approach.weight: interval(0, 3)
      reward.terms.ball_progress.weight: interval(0, 3)
