# Environment 3, the shooting chance (paper Fig. 2): attackers near the opponents' goal,
# the ball at attacker 0's feet, motionless defenders between them and the goal.
name: env3
defenders: 2              # the curriculum overrides this per stage (0 -> 1 -> 2)
max_defenders: 2
success: goal_after_all_touched
pin_defenders: false
ball_out: throw_in
time_limit: 10.0
control_timestep: 0.1     # s per decision (20 physics steps); dm_control's default is 0.025 (README)
physics_timestep: 0.005
history_obs: true         # own and teammate touched flags, time left (false: the 77-number layout)
pitch_size: [12.0, 9.0]
start:
  attackers: {x: [1.0, 3.5], y: [-3.0, 3.0], heading: [-0.4, 0.4]}
  defenders: {x: [4.2, 5.5], y: [-2.0, 2.0], heading: [2.8, 3.5]}
  ball: {x: [0.0, 0.0], y: [0.0, 0.0], heading: [0.0, 0.0]}
  ball_at_attacker: true
  ball_offset: 0.9
  min_separation: 1.6
