# Two still defenders (the paper's cones) for the whole budget: 30000 episodes, no curriculum.
# Against env=env4's final task this is the attackers that never met a defender that moves.
name: cones_only
reset_optimizer: false
stages:
  two_cones:
    env: {defenders: 2, opponents: still}
    episodes: 30000
