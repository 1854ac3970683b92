# @package _global_
# Abe et al., Figs. 6-7: Environment 2 (both attackers touch the ball, then a goal), reward
# shaping (+1 first touch, +1 second attacker's first touch, +10 target) against sparse (+10).
#   python run.py -m +experiment=paper_env2            # the whole study; run it again to continue it
#   python compare.py runs/studies/paper_env2 --level 0.2 --baseline reward=sparse
defaults:
  - override /env: env2
  - override /reward: shaped
  - override /curriculum: single

curriculum:
  stages:
    train: {episodes: 10000}   # the paper's Fig. 6 spans about 10000 episodes
eval: {every: 500, episodes: 32}

hydra:
  sweep:
    dir: runs/studies/paper_env2
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:
      reward: shaped,sparse
      agent: reinforce,ppo           # both learners, 5 seeds each
      seed: range(5)
