env:
  name: env3
  defenders: 2
  max_defenders: 2
  success: goal_after_all_touched
  pin_defenders: false
  ball_out: throw_in
  time_limit: 10.0
  control_timestep: 0.1
  physics_timestep: 0.005
  history_obs: true
  pitch_size:
  - 12.0
  - 9.0
  start:
    attackers:
      x:
      - 1.0
      - 3.5
      'y':
      - -3.0
      - 3.0
      heading:
      - -0.4
      - 0.4
    second_attacker: null
    defenders:
      x:
      - 4.2
      - 5.5
      'y':
      - -2.0
      - 2.0
      heading:
      - 2.8
      - 3.5
    ball:
      x:
      - 0.0
      - 0.0
      'y':
      - 0.0
      - 0.0
      heading:
      - 0.0
      - 0.0
    ball_at_attacker: true
    ball_offset: 0.9
    min_separation: 1.6
reward:
  name: shaped
  terms:
    goal_after_all_touched:
      weight: 10.0
    first_touch:
      weight: 1.0
    second_touch:
      weight: 1.0
curriculum:
  name: three_stage
  stages:
    no_defenders:
      env:
        defenders: 0
      reward: {}
      tasks: {}
      sampler: null
      rehearse: 0.0
      combine: any
      threshold: null
      window: 100
      min_episodes: 0
      episodes: 10000
      max_episodes: null
    one_defender:
      env:
        defenders: 1
      reward: {}
      tasks: {}
      sampler: null
      rehearse: 0.0
      combine: any
      threshold: null
      window: 100
      min_episodes: 0
      episodes: 10000
      max_episodes: null
    two_defenders:
      env:
        defenders: 2
      reward: {}
      tasks: {}
      sampler: null
      rehearse: 0.0
      combine: any
      threshold: null
      window: 100
      min_episodes: 0
      episodes: 10000
      max_episodes: null
  reset_optimizer: false
  episodes_scale: 1.0
agent:
  name: reinforce
  policy_hidden:
  - 810
  - 220
  - 60
  value_hidden:
  - 810
  - 63
  - 5
  activation: tanh
  gamma: 0.99
  policy_optimizer: rmsprop
  value_optimizer: adam
  policy_lr: 0.0001
  value_lr: 0.001
  init_std: 1.0
  orthogonal_init: false
  learn_std: true
  shared_policy: true
  normalize_obs: true
  obs_norm: slots
  normalize_advantage: true
  off_policy: truncated_is
  episodes_per_update: 16
  max_grad_norm: 10.0
  bf16: false
sim:
  backend: batch
  num_envs: 32
  nthread: 1
  torch_threads: 1
  stagger: true
eval:
  every: 500
  episodes: 32
  greedy: false
logger:
  name: csv
  steps_per_s_every: 100
trial:
  study: null
  storage: null
  number: null
seed: 4
checkpoint_every: 1000
objective: auto
progress: false
resume: null
