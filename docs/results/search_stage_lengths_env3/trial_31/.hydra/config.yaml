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
  opponents: still
  opponent_speed: 1.0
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
  name: three_stage_budget
  stages:
    no_defenders:
      env:
        defenders: 0
      reward: {}
      tasks: {}
      sampler: null
      rehearse: 0.0
      combine: any
      threshold: 0.772659888572756
      window: 100
      min_episodes: 0
      episodes: null
      max_episodes: 6500
      total_episodes: null
    one_defender:
      env:
        defenders: 1
      reward: {}
      tasks: {}
      sampler: null
      rehearse: 0.0
      combine: any
      threshold: 0.8754062490649096
      window: 100
      min_episodes: 0
      episodes: null
      max_episodes: 2500
      total_episodes: null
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
      episodes: null
      max_episodes: null
      total_episodes: 15000
  reset_optimizer: false
  episodes_scale: 1.0
agent:
  name: ppo
  actor_hidden:
  - 128
  - 128
  critic_hidden:
  - 128
  - 128
  activation: tanh
  shared_policy: true
  centralized_critic: false
  rollout_steps: 128
  epochs: 8
  minibatches: 8
  lr: 0.0003
  lr_anneal_steps: 0
  gamma: 0.99
  gae_lambda: 0.95
  clip_coef: 0.2
  clip_value: true
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  normalize_advantage: true
  normalize_obs: true
  obs_norm: slots
  normalize_reward: true
  value_norm: false
  init_std: 0.6
  min_std: 0.0
  squash: tanh
  bootstrap_truncated: true
  bf16: false
  fused: true
sim:
  backend: batch
  num_envs: 32
  nthread: 1
  torch_threads: 1
  stagger: true
  cross_cpu: true
opponent:
  agent: {}
  reward: zero_sum
  schedule: simultaneous
  team_change: 1000
  latest_ratio: 1.0
  snapshot_every: 10
  window: 10
  sampler: uniform
  elo_k: 16.0
  anchors: []
  saved: null
eval:
  every: 500
  episodes: 32
  greedy: false
  final_evals: 3
  opponents: []
logger:
  name: csv
  views: []
  steps_per_s_every: 100
  tracking_uri: null
  experiment: stepwise
  mode: offline
  entity: null
trial:
  study: stage_lengths
  storage: /work/study2/runs/studies/search_stage_lengths_env3/optuna.journal
  number: 31
seed: 0
checkpoint_every: 1000
objective: auto
progress: false
resume: null
