# The paper's 0 -> 1 -> 2 defender curriculum, but a stage keeps replaying the earlier
# stages' tasks on a fifth of its resets (uniformly among them), so promotion is not forgetting.
name: three_stage_rehearsal
reset_optimizer: false
episodes_scale: 1.0
stages:
  no_defenders:
    env: {defenders: 0}
    episodes: 10000
  one_defender:
    env: {defenders: 1}
    rehearse: 0.2               # share of resets on an earlier stage's task, in [0, 1)
    episodes: 10000
  two_defenders:
    env: {defenders: 2}
    rehearse: 0.2
    episodes: 10000
