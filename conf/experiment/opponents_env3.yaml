# @package _global_
# The paper's question with defenders that defend: Env 3's shooting chance against a keeper and
# a chaser at full speed (env=env4) as the final task, PPO, shaped reward, 5 seeds, 30000
# episodes a job, every condition evaluated every 500 episodes on the same panel of defenders.
#   python run.py -m +experiment=opponents_env3 hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1
#   python compare.py runs/studies/opponents_env3 --level 0.3 --baseline curriculum=none --at-final-stage 2500
defaults:
  - override /env: env4
  - override /reward: shaped
  - override /curriculum: none
  - override /agent: ppo

eval:
  every: 500
  episodes: 32
  opponents:                 # the panel: every condition is read on the same defenders
    - {opponents: still}
    - {opponents: chase, opponent_speed: 0.5}
    - {opponents: chase}
    - {opponents: [keeper, chase]}

hydra:
  sweep:
    dir: runs/studies/opponents_env3
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:                  # seed first: each seed's four conditions run before the next seed's
      seed: range(5)
      curriculum: none,cones_then_moving,strength,strength_lp
