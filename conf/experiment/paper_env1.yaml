# @package _global_
# Abe et al., Fig. 5: Environment 1 (score a goal, no interaction needed), extrinsic reward only.
#   python run.py -m +experiment=paper_env1            # the whole study; run it again to continue it
#   python compare.py runs/studies/paper_env1 --level 0.5
defaults:
  - override /env: env1
  - override /reward: env1
  - override /curriculum: single

curriculum:
  stages:
    train: {episodes: 10000}   # the paper's figure spans about 10000 episodes
eval: {every: 500, episodes: 32}

hydra:
  sweep:
    dir: runs/studies/paper_env1
    subdir: ${hydra.job.override_dirname}  # a job's directory is named by its overrides, so a rerun finds it
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:
      agent: reinforce,ppo           # both learners, 5 seeds each
      seed: range(5)
