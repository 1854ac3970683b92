# The paper's curriculum with still defenders (0 -> 1 -> 2 cones), then a stage against the
# base scenario's moving defenders (env=env4: keeper + chase), 7500 episodes each: 30000 in all.
name: cones_then_moving
reset_optimizer: false
episodes_scale: 1.0
stages:
  no_defenders:
    env: {defenders: 0, opponents: still}
    episodes: 7500
  one_defender:
    env: {defenders: 1, opponents: still}
    episodes: 7500
  two_cones:
    env: {defenders: 2, opponents: still}
    episodes: 7500
  two_moving:
    env: {defenders: 2}
    episodes: 7500
