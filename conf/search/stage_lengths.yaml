# @package _global_
# How to split a fixed budget between the 0-, 1- and 2-defender stages, and when to promote
# (conf/search_space/stage_lengths.yaml), pruned on the evaluations (asked only in the final
# stage: sweeps/trial_link.py) by the percentile rule at 75: a trial is cut only below the
# completed trials' lowest quarter, from 6000 episodes on (40% of a trial). Played back on the
# searches run so far (results.pruning_rules), the median rule cut the eventual best at every
# warm-up up to 60% of a trial in two of three (shaping, ppo_hyperband); this rule from 40% on
# cut neither one's two best:
#   python run.py -m search=stage_lengths hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: stage_lengths

hydra:
  sweeper:
    study_name: stage_lengths
    pruner:
      name: percentile
      options: {percentile: 75.0, n_startup_trials: 6, n_warmup_steps: 6000}
