# @package _global_
# search=shaping's space with a gentler pruner: a trial is cut only below the completed trials'
# lowest quarter (the percentile rule at 75), from 2000 episodes on. search=shaping's median rule
# from 1500 pruned all 23 trials after its six startup ones (trials 6-28), so its bar stayed
# those six; played back (results.pruning_rules) it would have cut its own best at 1500.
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
