# Promote when the success rate over the last `window` episodes reaches 60%,
# after at least min_episodes; max_episodes promotes anyway.
name: threshold
reset_optimizer: false
stages:
  no_defenders:
    env: {defenders: 0}
    threshold: 0.6
    window: 200
    min_episodes: 1000
    max_episodes: 10000
  one_defender:
    env: {defenders: 1}
    threshold: 0.6
    window: 200
    min_episodes: 1000
    max_episodes: 10000
  two_defenders:
    env: {defenders: 2}
    episodes: 10000
