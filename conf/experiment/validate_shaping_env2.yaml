# @package _global_
# search=shaping's answer checked on seeds it never ran (its trials run seed 0) at the paper's
# 10000 episodes: the best trial as a reward preset against reward=progress (its base) and the
# paper's reward=shaped, on search=shaping's own task (search_space/task/shaping.yaml), 5 fresh
# seeds each. The preset is written from the search:
#   python -m results.tuned runs/studies/search_shaping_env2 --group reward --base progress --name progress_tuned
#   python run.py -m +experiment=validate_shaping_env2 hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1
#   python compare.py runs/studies/validate_shaping_env2 --level 0.5 --baseline reward=shaped
#   python -m results.optuna_report runs/studies/search_shaping_env2/optuna.journal --out runs/studies/search_shaping_env2/optuna --validation runs/studies/validate_shaping_env2
defaults:
  - /search_space/task: shaping

curriculum:
  stages:
    train: {episodes: 10000}   # the paper's Fig. 6 length; the search's trials play 5000

hydra:
  sweep:
    dir: runs/studies/validate_shaping_env2
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:                  # seed first: each seed's three conditions run before the next seed's
      seed: range(100, 105)
      reward: progress_tuned,progress,shaped
