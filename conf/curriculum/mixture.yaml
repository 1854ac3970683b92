# One stage of three tasks: every reset draws 0, 1 or 2 defenders with equal weight, for
# three_stage's total budget. Evaluation plays the last task (2 defenders).
name: mixture
reset_optimizer: false
episodes_scale: 1.0
stages:
  mixture:
    sampler: mixture            # curriculum/samplers.py: fixed | mixture | learning_progress
    tasks:                      # name -> env overrides (and optional reward overrides), weight
      no_defenders: {env: {defenders: 0}, weight: 1.0}
      one_defender: {env: {defenders: 1}, weight: 1.0}
      two_defenders: {env: {defenders: 2}, weight: 1.0}
    episodes: 30000
