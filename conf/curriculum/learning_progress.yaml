# A learning-progress curriculum (Kanitscheider et al. 2021) over 0, 1 and 2 defenders: the
# weights follow |fast - slow| moving averages of each task's success, with a uniform floor.
# Weights per recomputation: curriculum.csv (and TensorBoard's curriculum/weight_<task>).
name: learning_progress
reset_optimizer: false
episodes_scale: 1.0
stages:
  learning_progress:
    sampler:
      name: learning_progress
      every: 200                # own-task episodes between recomputations of the weights
      fast_rate: 0.25           # the fast moving average's step per recomputation
      slow_rate: 0.05           # the slow one's
      epsilon: 0.2              # uniform floor: every task keeps at least epsilon / n
    tasks:
      no_defenders: {env: {defenders: 0}}
      one_defender: {env: {defenders: 1}}
      two_defenders: {env: {defenders: 2}}
    episodes: 30000
