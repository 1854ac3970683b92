# Learning progress (as conf/curriculum/learning_progress.yaml) over strength's four tasks: the
# base scenario's 2 defenders at speed 0, 0.33, 0.67 and 1.0, chosen as the agent learns. The
# last task (full speed) is what evaluation plays.
name: strength_lp
reset_optimizer: false
episodes_scale: 1.0
stages:
  strength_lp:
    sampler:
      name: learning_progress
      every: 200
      fast_rate: 0.25
      slow_rate: 0.05
      epsilon: 0.2
    env: {defenders: 2}
    tasks:
      speed_0: {env: {opponent_speed: 0.0}}
      speed_033: {env: {opponent_speed: 0.33}}
      speed_067: {env: {opponent_speed: 0.67}}
      speed_1: {env: {opponent_speed: 1.0}}
    episodes: 30000
