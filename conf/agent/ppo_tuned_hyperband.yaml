# agent=ppo_tuned_hyperband: trial 16 of Optuna study 'ppo_hyperband' (value 0.6562; 6 of 40 trials complete),
# ppo's values elsewhere. From docs/results/search_ppo_hyperband_env3/optuna.journal.gz, written by `python -m results.tuned docs/results/search_ppo_hyperband_env3 --group agent --base ppo --name ppo_tuned_hyperband`.
# A tuned value is a result only once fresh seeds confirm it (docs/reference/tuning.md).
# On 5 fresh seeds (+experiment=validate_ppo_env3, 5000 episodes): 0.65 against ppo's 0.50
# (+0.15, p = 0.22) (docs/results/README.md, Hyperband against the median pruner).
defaults:
- ppo
- _self_
bootstrap_truncated: false
clip_value: false
ent_coef: 0.0
epochs: 12
gae_lambda: 0.95
gamma: 0.98
init_std: 0.43039007376327143
lr: 0.00029659248624531407
min_std: 0.1
minibatches: 16
squash: tanh
