# @package _global_
# Abe et al., Fig. 8: Environment 3 (shooting chance, motionless defenders), the 0 -> 1 -> 2
# defender curriculum (10000 episodes a stage) against training on 2 defenders directly for
# the same 30000 episodes; shaped reward. compare.py shows both axes: total training episodes
# and final-stage episodes (the paper's Fig. 8 axis).
#   python run.py -m +experiment=paper_env3            # the whole study; run it again to continue it
#   python run.py -m +experiment=paper_env3 curriculum.episodes_scale=0.25   # what docs/results/ holds
#   python compare.py runs/studies/paper_env3 --level 0.1 --baseline curriculum=none --at-final-stage 2500
defaults:
  - override /env: env3
  - override /reward: shaped
  - override /curriculum: three_stage

eval: {every: 500, episodes: 32}

hydra:
  sweep:
    dir: runs/studies/paper_env3
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:
      curriculum: none,three_stage   # both 30000 episodes in all (conf/curriculum/)
      agent: reinforce,ppo           # both learners, 5 seeds each
      seed: range(5)
