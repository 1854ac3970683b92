# Environment 4: Env 3's shooting chance against defenders that defend: a keeper on an arc
# 1.5 m out from the goal's centre and a chaser that intercepts the ball from the goal side,
# both at full speed (opponents/). Env 3 with env.opponents=still is the paper's task.
defaults:
  - env3
  - _self_
name: env4
defenders: 2
opponents: [keeper, chase]   # one per defender slot; or one name for both (opponents/, README)
opponent_speed: 1.0          # 0: motionless, 1: full speed (each entry may set its own speed)
