# @package _global_
# What a search=shaping trial runs: PPO on Environment 2 (both attackers touch the ball, then a
# goal) with reward=progress (the paper's touch rewards and goal, and the two progress terms),
# 5000 episodes, evaluations every 500. The search (search/shaping.yaml) and the study that
# validates its best trial at the paper's 10000 episodes (experiment/validate_shaping_env2.yaml)
# both include it.
defaults:
  - override /env: env2
  - override /curriculum: single
  - override /agent: ppo
  - override /reward: progress

# the cross-CPU mode (docs/reference/run.md, "Across machines"): a trial or validation run
# resumed on another CPU kind, or rerun on one, computes the same rows
sim: {cross_cpu: true}
agent: {fused: true}

curriculum:
  stages:
    train: {episodes: 5000}
eval:
  every: 500
  episodes: 32
