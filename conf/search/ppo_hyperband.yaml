# @package _global_
# The PPO search (conf/search_space/ppo.yaml) with multi-fidelity pruning: Hyperband over
# successive-halving brackets on the evaluations (every 500 episodes), its rungs from 500
# episodes up by a factor 3 (500, 1500, 4500) to the 5000-episode budget. A study of its own, so
# it compares with search=ppo at equal trial count (a trial: 5000 episodes, stage_lengths' 15000):
#   python run.py -m search=ppo_hyperband hydra.sweeper.workers=2 sim.nthread=1 progress=false
defaults:
  - /search_space: ppo

hydra:
  sweeper:
    study_name: ppo_hyperband
    pruner:
      name: hyperband
      options: {min_resource: 500, max_resource: 5000, reduction_factor: 3}
