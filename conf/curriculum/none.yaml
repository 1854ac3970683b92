# No curriculum: the final task (2 defenders) only, with three_stage's total budget.
name: none
reset_optimizer: false
stages:
  two_defenders:
    env: {defenders: 2}
    episodes: 30000
