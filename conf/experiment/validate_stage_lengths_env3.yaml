# @package _global_
# search=stage_lengths' answer checked on seeds it never ran (its trials run seed 0): the best
# trial's caps and thresholds as a curriculum preset against the paper's split of the same
# 15000 episodes (three_stage_budget at its defaults: 5000 each) and against no curriculum
# (none_budget: the final task for 15000), on the search's own task
# (search_space/task/stage_lengths.yaml), 5 fresh seeds each. The preset is written from the search:
#   python -m results.tuned runs/studies/search_stage_lengths_env3 --group curriculum --base three_stage_budget --name three_stage_budget_tuned
#   python run.py -m +experiment=validate_stage_lengths_env3 hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1
#   python compare.py runs/studies/validate_stage_lengths_env3 --level 0.3 --final-evals 3 --baseline curriculum=three_stage_budget
#   python -m results.optuna_report runs/studies/search_stage_lengths_env3/optuna.journal --out runs/studies/search_stage_lengths_env3/optuna --validation runs/studies/validate_stage_lengths_env3
defaults:
  - /search_space/task: stage_lengths

hydra:
  sweep:
    dir: runs/studies/validate_stage_lengths_env3
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:                  # seed first: each seed's three conditions run before the next seed's
      seed: range(100, 105)
      curriculum: three_stage_budget_tuned,three_stage_budget,none_budget
