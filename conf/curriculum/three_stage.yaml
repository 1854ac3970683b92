# The paper's curriculum on Environment 3: 0 -> 1 -> 2 defenders, 10000 episodes each.
name: three_stage
reset_optimizer: false   # true: fresh optimiser state at each stage (weights always carry over)
episodes_scale: 1.0      # every stage's episode counts times this (0.2: a fifth of the budget)
stages:
  no_defenders:
    env: {defenders: 0}
    episodes: 10000
  one_defender:
    env: {defenders: 1}
    episodes: 10000
  two_defenders:
    env: {defenders: 2}
    episodes: 10000
