# A learnability curriculum over 0, 1 and 2 defenders: the weights follow p (1 - p) of each
# task's moving-average success p (highest where success is near one half; Rutherford et al.
# 2024), with a uniform floor. Weights and averages per recomputation: curriculum.csv.
name: learnability
reset_optimizer: false
episodes_scale: 1.0
stages:
  learnability:
    sampler:
      name: learnability
      every: 200                # own-task episodes between recomputations of the weights
      rate: 0.25                # the moving average's step per recomputation
      epsilon: 0.2              # uniform floor: every task keeps at least epsilon / n
    tasks:
      no_defenders: {env: {defenders: 0}}
      one_defender: {env: {defenders: 1}}
      two_defenders: {env: {defenders: 2}}
    episodes: 30000
