# Environment 2: as env1, but success = every attacker touched the ball, then a goal.
name: env2
defenders: 0
max_defenders: 2          # observation slots, equal in every scenario so weights carry over
success: goal_after_all_touched          # goal | goal_after_all_touched
pin_defenders: false      # true: defenders welded to the pitch instead of pushable
ball_out: throw_in        # throw_in (dm_control's rule) | end (episode ends)
time_limit: 10.0          # seconds: 100 decisions at 0.1 s
control_timestep: 0.1     # s per decision (20 physics steps); dm_control's default is 0.025 (README)
physics_timestep: 0.005
history_obs: true         # own and teammate touched flags, time left (false: the 77-number layout)
pitch_size: [12.0, 9.0]   # half length, half width (m); the field detector is inside it
start:
  attackers: {x: [-3.0, -1.0], y: [-2.5, 2.5], heading: [-0.5, 0.5]}
  defenders: {x: [3.5, 5.0], y: [-2.0, 2.0], heading: [2.8, 3.5]}
  ball: {x: [0.0, 2.0], y: [-2.0, 2.0], heading: [0.0, 0.0]}
  ball_at_attacker: false
  ball_offset: 0.9
  min_separation: 1.6
