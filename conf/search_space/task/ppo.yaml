# @package _global_
# What a search=ppo trial runs, without the search: PPO on Env 3's first stage (0 defenders)
# with the paper's shaping, 5000 episodes, evaluations every 500 episodes. The search space
# (../ppo.yaml) and the study that validates its best trial on fresh seeds
# (experiment/validate_ppo_env3.yaml) both include it, so the two never drift apart.
defaults:
  - override /curriculum: single
  - override /agent: ppo
  - override /reward: shaped

# the cross-CPU mode (docs/reference/run.md, "Across machines"): a trial or validation run
# resumed on another CPU kind, or rerun on one, computes the same rows
sim: {cross_cpu: true}
agent: {fused: true}

curriculum:
  stages:
    train:
      episodes: 5000
      env: {defenders: 0}
eval:
  every: 500
  episodes: 64
