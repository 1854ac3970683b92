# @package _global_
# search=ppo's answer checked on seeds it never ran (its trials run seed 0): the best trial of
# each PPO search as a preset, against today's defaults, on search=ppo's own task
# (search_space/task/ppo.yaml), 5 fresh seeds each. The presets are written from the searches:
#   python -m results.tuned runs/studies/search_ppo_env3 --group agent --base ppo --name ppo_tuned
#   python -m results.tuned runs/studies/search_ppo_hyperband_env3 --group agent --base ppo --name ppo_tuned_hyperband
#   python run.py -m +experiment=validate_ppo_env3 hydra/launcher=joblib hydra.launcher.n_jobs=2 sim.nthread=1
#   python compare.py runs/studies/validate_ppo_env3 --level 0.8 --baseline agent=ppo
#   python -m results.optuna_report runs/studies/search_ppo_env3/optuna.journal --out runs/studies/search_ppo_env3/optuna --validation runs/studies/validate_ppo_env3
defaults:
  - /search_space/task: ppo

hydra:
  sweep:
    dir: runs/studies/validate_ppo_env3
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [experiment, +experiment, progress, sim.nthread, sim.torch_threads, hydra.launcher.n_jobs]
  sweeper:
    params:                  # seed first: each seed's three conditions run before the next seed's
      seed: range(100, 105)
      agent: ppo_tuned,ppo_tuned_hyperband,ppo
