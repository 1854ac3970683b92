# @package _global_
# The stage-length search (conf/search_space/stage_lengths.yaml) with multi-fidelity pruning:
# Hyperband over successive-halving brackets on the evaluations (every 500 episodes), its rungs
# from 1000 episodes up by a factor 3 (1000, 3000, 9000) to the 15000-episode budget. A study of
# its own, so it compares with search=stage_lengths at equal trial count:
#   python run.py -m search=stage_lengths_hyperband hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: stage_lengths

hydra:
  sweeper:
    study_name: stage_lengths_hyperband
    pruner:
      name: hyperband
      options: {min_resource: 1000, max_resource: 15000, reduction_factor: 3}
