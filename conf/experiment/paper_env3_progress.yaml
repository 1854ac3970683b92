# @package _global_
# Fig. 8's question with progress shaping (conf/reward/progress.yaml): does the 0 -> 1 -> 2
# defender curriculum still buy anything when the reward guides the pass? PPO, 5 seeds, both
# curricula 30000 episodes in all.
#   python run.py -m +experiment=paper_env3_progress   # run it again to continue it
#   python compare.py runs/studies/paper_env3_progress --level 0.5 --baseline curriculum=none --at-final-stage 2500
defaults:
  - override /env: env3
  - override /reward: progress
  - override /curriculum: three_stage
  - override /agent: ppo

eval: {every: 500, episodes: 32}

hydra:
  sweep:
    dir: runs/studies/paper_env3_progress
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:
      curriculum: none,three_stage
      seed: range(5)
