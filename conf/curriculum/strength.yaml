# Opponent strength as the curriculum's axis: the base scenario's 2 defenders (env=env4: keeper
# + chase) from motionless to full speed, 0 -> 0.33 -> 0.67 -> 1.0, 7500 episodes each.
name: strength
reset_optimizer: false
episodes_scale: 1.0
stages:
  speed_0:
    env: {defenders: 2, opponent_speed: 0.0}
    episodes: 7500
  speed_033:
    env: {defenders: 2, opponent_speed: 0.33}
    episodes: 7500
  speed_067:
    env: {defenders: 2, opponent_speed: 0.67}
    episodes: 7500
  speed_1:
    env: {defenders: 2, opponent_speed: 1.0}
    episodes: 7500
