# The paper's 0 -> 1 -> 2 defenders on a fixed budget of 15000 episodes (half the paper's): the
# first two stages promote on a success threshold or at a cap, and the final stage plays until
# the run has played 15000 in all, so an early promotion gives its episodes to the final task.
# At the defaults below (no early promotion reachable: threshold 1.0) it is the paper's split,
# 5000 each. search=stage_lengths tunes the caps and thresholds.
name: three_stage_budget
reset_optimizer: false
episodes_scale: 1.0
stages:
  no_defenders:
    env: {defenders: 0}
    threshold: 1.0
    max_episodes: 5000
  one_defender:
    env: {defenders: 1}
    threshold: 1.0
    max_episodes: 5000
  two_defenders:
    env: {defenders: 2}
    total_episodes: 15000
