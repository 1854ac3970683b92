# No curriculum on three_stage_budget's budget: the final task (2 defenders) for 15000 episodes,
# the baseline of the stage-length search's validation (experiment/validate_stage_lengths_env3.yaml).
name: none_budget
reset_optimizer: false
stages:
  two_defenders:
    env: {defenders: 2}
    episodes: 15000
