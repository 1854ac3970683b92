# @package _global_
# Tune PPO's own settings (conf/search_space/ppo.yaml: Env 3, 0 defenders, 5000 episodes a
# trial), pruned by the median rule on the evaluations:
#   python run.py -m search=ppo hydra.sweeper.workers=2 sim.nthread=1 progress=false
# Validate the best on fresh seeds (the search runs seed 0): docs/results/README.md, search_ppo_env3.
defaults:
  - /search_space: ppo

hydra:
  sweeper:
    study_name: ppo
    pruner:
      name: median
      options: {n_startup_trials: 6, n_warmup_steps: 1500}
