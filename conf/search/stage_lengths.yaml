# @package _global_
# How to split a fixed budget between the 0-, 1- and 2-defender stages, and when to promote
# (conf/search_space/stage_lengths.yaml), pruned on the evaluations (asked only in the final
# stage: sweeps/trial_link.py) by the percentile rule at 75: a trial is cut only below the
# completed trials' lowest quarter, from 6000 episodes on (40% of a trial): gentler than the
# median while few trials are complete and the bar is the startup trials alone (search=shaping's
# median rule cut the 23 trials that followed its six). Played back (results.pruning_rules),
# the median cut the eventual best at every warm-up up to 60% of a trial in search=shaping and
# ppo_hyperband; this rule from 40% on kept ppo_hyperband's best, not shaping's (which rose
# from 0.62 to 0.84 at its last evaluation):
#   python run.py -m search=stage_lengths hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: stage_lengths

hydra:
  sweeper:
    study_name: stage_lengths
    pruner:
      name: percentile
      options: {percentile: 75.0, n_startup_trials: 6, n_warmup_steps: 6000}
