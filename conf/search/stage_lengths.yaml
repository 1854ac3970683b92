# @package _global_
# How to split a fixed budget between the 0-, 1- and 2-defender stages, and when to promote
# (conf/search_space/stage_lengths.yaml), pruned by the median rule on the evaluations (asked
# only in the final stage: sweeps/trial_link.py):
#   python run.py -m search=stage_lengths hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: stage_lengths

hydra:
  sweeper:
    study_name: stage_lengths
    pruner:
      name: median
      options: {n_startup_trials: 6, n_warmup_steps: 5000}
