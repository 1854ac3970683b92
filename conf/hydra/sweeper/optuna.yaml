# stepwise's Optuna 5 sweeper: python run.py -m hydra/sweeper=optuna <key>=<search space> ...
# Options are checked against hydra_plugins/stepwise_optuna_sweeper/config.py.
defaults:
  - optuna_schema

study_name: stepwise
storage: null            # null: <sweep dir>/optuna.journal (JournalFileBackend, no server); a path; or an RDB URL
heartbeat: 60            # RDB only: seconds between running trials' heartbeats; a trial silent for 2x this is failed (one of this host's: resumed)
direction: maximize      # or [maximize, minimize] with two metrics
metrics: [objective]     # summary.json numbers: objective, final_success_rate, last_eval_success_rate, episodes, env_steps, sim_seconds, wall_seconds
n_trials: 20             # trials in the study in all (earlier sweeps and other processes count)
n_jobs: 1                # trials per launcher batch (with hydra/launcher=joblib: run in parallel)
workers: 1               # sweeper processes sharing the study, each starting a trial when its last ends
sampler:
  name: tpe              # tpe | random | cmaes | grid | nsga2
  seed: null
  options: {}            # keyword arguments of the Optuna sampler, e.g. {n_startup_trials: 5}
pruner:
  name: none             # none | median | percentile | successive_halving | hyperband | threshold
  options: {}            # e.g. {n_startup_trials: 3, n_warmup_steps: 1000}
params: {}               # key: search space, e.g. reward.terms.first_touch.weight: interval(0, 2)
