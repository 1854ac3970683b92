# agent=ppo_tuned: trial 22 of Optuna study 'ppo' (value 0.8594; 21 of 40 trials complete),
# ppo's values elsewhere. From docs/results/search_ppo_env3/optuna.journal.gz, written by `python -m results.tuned docs/results/search_ppo_env3 --group agent --base ppo --name ppo_tuned`.
# A tuned value is a result only once fresh seeds confirm it (docs/reference/tuning.md).
# On 5 fresh seeds (+experiment=validate_ppo_env3, 5000 episodes): 0.71 against ppo's 0.50
# (+0.21, p = 0.032) (docs/results/README.md, PPO's own settings).
defaults:
- ppo
- _self_
bootstrap_truncated: false
clip_value: false
ent_coef: 0.003
epochs: 12
gae_lambda: 0.9
gamma: 0.995
init_std: 0.39996367283715173
lr: 0.00031291104803875047
min_std: 0.0
minibatches: 8
squash: tanh
