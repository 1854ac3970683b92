"""The job's side of a sweep: the trial it runs, its intermediate reports and pruning.

The sweeper hands each job `trial.study`, `trial.storage` and `trial.number`; the job
reports every evaluation's success rate at step = total training episodes (so trials
with different stage lengths are compared at equal training cost; the evaluation's
scheduled point k * eval.every, so that every trial reports at the same steps) and stops when the
study's pruner says so, which it asks only in the curriculum's final stage: before it a trial's
evaluations on the final task measure the detour its earlier stages take, which pays (or not)
only once it plays the final task, so a pruner there would answer the stage-length question by
cutting long early stages. Nor is it asked at the run's last evaluation: a trial that has played
its whole budget completes with its value (search=shaping's median rule had cut one there).
The sweeper, not the job, tells the trial's final state.
"""
from __future__ import annotations

from pathlib import Path

import optuna

from curriculum.experiment import TrialConfig
from curriculum.orchestrator import Pruned
from curriculum.run_dir import write_json
from config_error import ConfigError
from sweeps.study import PRUNER_ATTR, make_pruner, open_storage


class TrialLink:
    def __init__(self, cfg: TrialConfig, run_dir: Path):
        if cfg.study is None or cfg.storage is None:
            raise ConfigError("trial.number is set, so trial.study and trial.storage must be too")
        storage = open_storage(cfg.storage)
        try:
            study_id = storage.get_study_id_from_name(cfg.study)
            trial_id = storage.get_trial_id_from_study_id_trial_number(study_id, cfg.number)
        except KeyError as e:
            raise ConfigError(f"trial: {e} (trial.study={cfg.study!r}, trial.storage={cfg.storage!r}, "
                              f"trial.number={cfg.number})") from None
        pruner = make_pruner(storage.get_study_user_attrs(study_id).get(PRUNER_ATTR))
        study = optuna.load_study(study_name=cfg.study, storage=storage, pruner=pruner,
                                  sampler=optuna.samplers.RandomSampler())
        self.multi_objective = len(study.directions) > 1  # Optuna prunes single-objective studies only
        self.trial = optuna.trial.Trial(study, trial_id)
        self.trial.set_user_attr("run_dir", str(Path(run_dir).resolve()))
        write_json(Path(run_dir) / "trial.json", {"study": cfg.study, "storage": cfg.storage,
                                                   "number": cfg.number})

    def report(self, episodes: int, success_rate: float, ask_pruner: bool) -> None:
        if self.multi_objective:
            return
        self.trial.report(success_rate, step=episodes)
        if ask_pruner and self.trial.should_prune():
            raise Pruned(f"pruned by the study's pruner at episode {episodes} (success {success_rate:.3f})")
