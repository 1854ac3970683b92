# @package _global_
# Which opponents make attackers that beat the most defenders? Env 3's shooting chance with two
# defenders, PPO on both sides, shaped reward, 5 seeds, 30000 attacker episodes a job, four ways
# to train: against cones only, against env4's scripted keeper + chaser (curriculum=none), in
# self-play from scratch, and cones -> scripted -> self-play (to_selfplay). Self-play alternates
# (one team learns for 1000 episodes while the other is frozen), and the frozen team plays a past
# snapshot half the time, chosen by PFSP (curriculum/pool.py). Every condition is read on the same
# scripted panel; the cross-play matrix (results.crossplay) reads the final attackers against the
# final defenders of the self-play groups.
#   python run.py -m +experiment=selfplay_env3 hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1
#   python compare.py runs/studies/selfplay_env3 --level 0.3 --baseline curriculum=cones_only
#   python -m results.crossplay --attackers runs/studies/selfplay_env3 relay --defenders runs/studies/selfplay_env3 \
#       still chase@0.5 chase@1 keeper+chase@1 --baseline cones_only --out runs/studies/selfplay_env3/crossplay --jobs 2
defaults:
  - override /env: env4
  - override /reward: shaped
  - override /curriculum: none
  - override /agent: ppo

opponent:
  schedule: alternate
  team_change: 1000
  latest_ratio: 0.5
  snapshot_every: 5
  window: 10
  sampler: {name: pfsp, weighting: squared, floor: 0.05}
  anchors:                   # the defender learner read each evaluation against attackers that do not learn
    - {scripted: relay}      # (played where the final task's defenders learn: selfplay, to_selfplay)

eval:
  every: 500
  episodes: 32
  opponents:                 # the panel: every condition's attackers are read on the same defenders
    - {opponents: still}
    - {opponents: chase, opponent_speed: 0.5}
    - {opponents: chase}
    - {opponents: [keeper, chase]}

hydra:
  sweep:
    dir: runs/studies/selfplay_env3
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:                  # seed first: each seed's four conditions run before the next seed's
      seed: range(5)
      curriculum: cones_only,none,selfplay,to_selfplay
