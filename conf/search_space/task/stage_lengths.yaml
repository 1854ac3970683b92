# @package _global_
# What a search=stage_lengths trial runs: PPO, the paper's shaping, the 0 -> 1 -> 2 defender
# curriculum on a fixed budget of 15000 episodes (curriculum=three_stage_budget), evaluations
# every 500 on the final task. The search space (../stage_lengths.yaml) and the study that
# validates its best trial (experiment/validate_stage_lengths_env3.yaml) both include it.
defaults:
  - override /curriculum: three_stage_budget
  - override /agent: ppo
  - override /reward: shaped

# the cross-CPU mode (docs/reference/run.md, "Across machines"): a trial or validation run
# resumed on another CPU kind, or rerun on one, computes the same rows
sim: {cross_cpu: true}
agent: {fused: true}

eval:
  every: 500
  episodes: 32
  # a trial's value is the mean of its last 3 evaluations (14000-15000 episodes): in the published
  # searches a completed trial's last three evaluations differ by about their binomial noise
  # (root mean square 0.085 in search=ppo, 0.078 expected of 64 episodes; search=shaping 0.091
  # against 0.116 of 32), so one evaluation ranks the top trials on noise and flatters the best
  final_evals: 3
