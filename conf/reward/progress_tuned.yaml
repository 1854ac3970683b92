# reward=progress_tuned: trial 4 of Optuna study 'shaping' (value 0.8438; 10 of 40 trials complete),
# progress's values elsewhere. From docs/results/search_shaping_env2/optuna.journal.gz, written by `python -m results.tuned docs/results/search_shaping_env2 --group reward --base progress --name progress_tuned`.
# A tuned value is a result only once fresh seeds confirm it (docs/reference/tuning.md).
# On 5 fresh seeds (+experiment=validate_shaping_env2, 10000 episodes): 0.81 against progress's 0.79
# (+0.01, p = 0.90): no better than its base (docs/results/README.md, the shaping magnitudes).
defaults:
- progress
- _self_
terms:
  ball_approach:
    weight: 1.859637423892807
  ball_progress:
    weight: 2.584379734768075
  first_touch:
    weight: 1.4803165788261388
  goal_after_all_touched:
    weight: 1.5062805341210401
  second_touch:
    weight: 1.8262429650536185
