# @package _global_
# How to split a fixed budget between the 0-, 1- and 2-defender stages, and when to promote
# (conf/search_space/stage_lengths.yaml), pruned on the evaluations (asked only in the final
# stage: sweeps/trial_link.py) by the percentile rule at 75: a trial is cut only below the
# completed trials' lowest quarter, from 9000 episodes on (60% of a trial). From 6000, the first
# setting (trials 0-8 ran under it; 9 and 10 were stopped short of 6000), played back on this
# search's first 8 completed trials (results.pruning_rules), cut its 2nd and 4th best (trials 5
# and 4, at 6000 and 6500): a trial promoted at 5200 was judged on 1-2 final-stage evaluations
# against trials promoted at 2500.
# From 7000-10000 it cut none of the best 5 (1 of 8). 9000 leaves a trial promoted by 6000 six
# final-stage evaluations before it can be cut. (search=shaping's median rule cut the 23 trials
# after its six; the median cut the eventual best in shaping and ppo_hyperband played back.)
#   python run.py -m search=stage_lengths hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: stage_lengths

hydra:
  sweeper:
    study_name: stage_lengths
    pruner:
      name: percentile
      options: {percentile: 75.0, n_startup_trials: 6, n_warmup_steps: 9000}
