# @package _global_
# search=shaping's space with a gentler pruner: a trial is cut only below the completed trials'
# lowest quarter (the percentile rule at 75), from 2000 episodes on. search=shaping's median rule
# from 1500 pruned every trial after its 6 startup ones, and played back (results.pruning_rules)
# it would have cut its own best at 1500; this rule from 2000 cut neither of its two best.
# A study of its own, so the two pruners compare at equal trial count:
#   python run.py -m search=shaping_percentile hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: shaping

hydra:
  sweeper:
    study_name: shaping_percentile
    pruner:
      name: percentile
      options: {percentile: 75.0, n_startup_trials: 6, n_warmup_steps: 2000}
