# Cones, then scripted defenders, then defenders that learn: 0 -> 2 cones -> keeper + chase at
# full speed -> self-play against the away learner (opponent `learn`, curriculum/away.py; its
# settings under `opponent`), 7500 episodes each: 30000 in all. The away learner starts in the
# last stage, from its own fresh weights; evaluation plays the final task (the learned defenders)
# or, with eval.opponents, a fixed scripted panel.
name: to_selfplay
reset_optimizer: false
episodes_scale: 1.0
stages:
  no_defenders:
    env: {defenders: 0, opponents: still}
    episodes: 7500
  two_cones:
    env: {defenders: 2, opponents: still}
    episodes: 7500
  scripted:
    env: {defenders: 2, opponents: [keeper, chase], opponent_speed: 1.0}
    episodes: 7500
  selfplay:
    env: {defenders: 2, opponents: learn}
    episodes: 7500
