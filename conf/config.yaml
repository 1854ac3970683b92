# stepwise: one run = env (scenario) + reward (terms) + curriculum (stages) + agent + sim.
defaults:
  - stepwise_schema
  - env: env3
  - reward: shaped
  - curriculum: three_stage
  - agent: reinforce
  - sim: batch
  - logger: csv           # logger=tensorboard adds TensorBoard files (conf/logger/)
  - opponent: null        # opponent=learn: a second learner plays the defenders (conf/opponent/)
  - _self_
  - search: null          # a tuning preset for hydra/sweeper=optuna: -m search=shaping (conf/search/)

seed: 0
checkpoint_every: 1000    # training episodes between checkpoints (also at every stage end)
objective: auto           # auto | eval | train: what run.py returns to sweepers
progress: true
resume: null              # a run directory to continue: python run.py resume=runs/<date>/<time>
opponent:                 # the away learner, for tasks whose env.opponents is learn (curriculum/away.py)
  agent: {}               # its agent config: keys over the attackers' (agent); {}: the same learner
  reward: zero_sum        # minus the attackers' extrinsic reward, every step; or {terms: {goal: {weight: -10}, ...}}
  schedule: simultaneous  # simultaneous | alternate (one team learns at a time)
  team_change: 1000       # alternate: training episodes before the learning team swaps
  latest_ratio: 1.0       # alternate: the frozen team plays its latest policy with this probability, else a snapshot
  snapshot_every: 10      # the learning team's updates between snapshots (<run>/pool/, with latest_ratio < 1)
  window: 10              # snapshots kept per team
  sampler: uniform        # uniform | pfsp, or {name: pfsp, weighting: squared|variance, floor: 0.0, games: 128}
  elo_k: 16.0             # the Elo step of ratings.csv
  anchors: []             # finished runs whose attackers every evaluation plays the defender learner against (eval.csv defended_<name>)
  saved: null             # a finished self-play run whose defenders play tasks of opponent `saved` (frozen)
eval:
  every: 500              # training episodes between evaluations on the final task; 0 = off
  episodes: 32
  greedy: false
  final_evals: 1          # the eval objective: the mean of the last this many evaluations
  opponents: []           # a fixed panel of defenders every evaluation plays (README: opponents)

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  output_subdir: null     # run.py writes .hydra/ itself, once a job holds its directory and runs in it
