"""stepwise's Hydra sweeper on Optuna 5 (hydra/sweeper=optuna); Hydra finds it in hydra_plugins."""
