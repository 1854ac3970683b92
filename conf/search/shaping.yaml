# @package _global_
# Tune the shaping magnitudes on Environment 2 (conf/search_space/shaping.yaml: PPO, 5000
# episodes a trial), pruned by the median rule on the evaluations:
#   python run.py -m search=shaping hydra.sweeper.workers=2 sim.nthread=1 progress=false
# Validate the best on fresh seeds at 10000 episodes (the search runs seed 0): +experiment=validate_shaping_env2.
defaults:
  - /search_space: shaping

hydra:
  sweeper:
    study_name: shaping
    pruner:
      name: median
      options: {n_startup_trials: 6, n_warmup_steps: 1500}
