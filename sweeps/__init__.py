"""Optuna studies for stepwise sweeps: search spaces, storage, samplers, pruners, the job's side."""
