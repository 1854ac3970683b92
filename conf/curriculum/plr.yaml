# Prioritized Level Replay (Jiang et al. 2021) over 0, 1 and 2 defenders: each episode is
# scored by the learner's positive value loss (its mean positive GAE), tasks are ranked by
# their moving-average score, and the weights favour the top ranks (temperature) while a
# staleness share brings back tasks not played for a while. Weights and scores per
# recomputation: curriculum.csv. Needs an agent with a value function (both agents have one).
name: plr
reset_optimizer: false
episodes_scale: 1.0
stages:
  plr:
    sampler:
      name: plr
      every: 200                # own-task episodes between recomputations of the weights
      temperature: 0.1          # of the rank prioritisation h^(1/temperature), h = 1 / rank
      staleness: 0.1            # the weights' share given by episodes since each task was played
      rate: 1.0                 # the score's moving-average step per recomputation (1: the latest)
      gamma: 0.99               # discount and GAE lambda of the episode score
      gae_lambda: 0.95
      epsilon: 0.0              # uniform floor, as the other adaptive samplers have
    tasks:
      no_defenders: {env: {defenders: 0}}
      one_defender: {env: {defenders: 1}}
      two_defenders: {env: {defenders: 2}}
    episodes: 30000
