# @package _global_
# Curricula that choose tasks as they go, on Env 3 (shaped reward), PPO, 5 seeds, each 30000
# episodes in all and evaluated on 2 defenders every 500. `none` and `three_stage` are the PPO
# jobs of paper_env3 (the same configs), so this study runs only the three new curricula:
#   python run.py -m +experiment=paper_env3 agent=ppo      # none, three_stage (if not yet run)
#   python run.py -m +experiment=curricula_env3            # rehearsal, mixture, learning progress
#   python compare.py runs/studies/curricula_env3 runs/studies/paper_env3/agent=ppo,* \
#       --level 0.5 --baseline curriculum=none --at-final-stage 2500 --by-task 1000
#   python -m results.probe runs/studies/curricula_env3 --defenders 0   # what each policy kept
defaults:
  - override /env: env3
  - override /reward: shaped
  - override /curriculum: mixture
  - override /agent: ppo

eval: {every: 500, episodes: 32}

hydra:
  sweep:
    dir: runs/studies/curricula_env3
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:
      curriculum: three_stage_rehearsal,mixture,learning_progress
      seed: range(5)
