"""A Hydra Sweeper that drives an Optuna 5 study with ask/tell.

Each round asks up to n_jobs trials, launches them as one batch through the configured
launcher (basic: one after another in this process; joblib: in parallel worker
processes), and tells each trial's end from its job's return: the objective, TrialPruned
(the job's own pruning, see sweeps/trial_link.py) or a failure with its reason. With
workers > 1, that many sweeper processes share the study (steady state, see workers.py).
"""
from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any, List

import optuna
from hydra.core.plugins import Plugins
from hydra.core.utils import JobStatus
from hydra.plugins.sweeper import Sweeper
from omegaconf import DictConfig, OmegaConf
from optuna.trial import TrialState

from config_error import ConfigError
from sweeps import space as search_space
from sweeps.shared_study import (SWEEPER_ATTR, adopt_orphans, ask_lock, ask_trials, fail_stale_trials, heartbeats,
                                 sweeper_id, worker_seed)
from sweeps.study import PRUNER_ATTR, is_url, make_pruner, make_sampler, open_storage

from . import workers as sweep_workers

log = logging.getLogger(__name__)
METRICS = ("objective", "final_success_rate", "last_eval_success_rate", "episodes", "env_steps",
           "sim_seconds", "wall_seconds")


def _quote(value: str) -> str:
    if "'" in value:
        raise ConfigError(f"hydra.sweeper: {value!r} contains a single quote, which cannot be passed to a job")
    return f"'{value}'"


class OptunaSweeper(Sweeper):
    def __init__(self, study_name, storage, heartbeat, direction, metrics, n_trials, n_jobs, workers, sampler,
                 pruner, params):
        self.study_name, self.storage, self.heartbeat = study_name, storage, heartbeat
        self.directions = list(direction) if isinstance(direction, (list, tuple)) or OmegaConf.is_list(direction) \
            else [direction]
        self.metrics = list(metrics)
        self.n_trials, self.n_jobs, self.workers = n_trials, n_jobs, workers
        self.sampler = OmegaConf.to_container(sampler) if isinstance(sampler, DictConfig) else dict(sampler)
        self.pruner = OmegaConf.to_container(pruner) if isinstance(pruner, DictConfig) else dict(pruner)
        self.params = dict(params or {})
        self.job_idx = 0
        self.adopted: List[int] = []  # trial ids taken over from dead sweepers on this host, not yet run

    def setup(self, *, hydra_context, task_function, config) -> None:
        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    # --- checks before anything is written --------------------------------------------
    def _check(self) -> None:
        for d in self.directions:
            if d not in ("maximize", "minimize"):
                raise ConfigError(f"hydra.sweeper.direction={d!r}: allowed maximize, minimize (or a list of them)")
        if len(self.directions) != len(self.metrics):
            raise ConfigError(f"hydra.sweeper.metrics={self.metrics} needs one direction each; "
                              f"direction={self.directions}")
        for m in self.metrics:
            if m not in METRICS:
                raise ConfigError(f"hydra.sweeper.metrics: {m!r} is not a summary.json number; "
                                  f"allowed {', '.join(METRICS)}")
        if len(self.directions) > 1 and self.pruner["name"] != "none":
            raise ConfigError("hydra.sweeper.pruner: Optuna prunes single-objective studies only; "
                              "use pruner.name=none with several directions")
        if self.workers > 1 and str(self.storage or "").startswith("sqlite"):
            raise ConfigError(f"hydra.sweeper.workers={self.workers} with SQLite storage: SQLite takes one "
                              "writer at a time; use the default journal file (storage=null) or a server database")
        if min(self.n_trials, self.n_jobs, self.workers, self.heartbeat) < 1:
            raise ConfigError(f"hydra.sweeper.n_trials={self.n_trials}, n_jobs={self.n_jobs}, "
                              f"workers={self.workers}, heartbeat={self.heartbeat}: each must be >= 1")

    def sweep(self, arguments: List[str]) -> Any:
        try:
            return self._sweep(arguments)
        except ConfigError as e:
            raise SystemExit(f"stepwise: error: {e}") from None

    def _sweep(self, arguments: List[str]) -> Any:
        self._check()
        space = search_space.parse([f"{k}={v}" for k, v in self.params.items()] + list(arguments),
                                   self.hydra_context.config_loader)
        if not space.distributions:
            raise ConfigError("hydra/sweeper=optuna: nothing to search; give a search space such as "
                              "'reward.terms.first_touch.weight=interval(0,2)' or use search=<preset>")
        grid = space.grid() if self.sampler["name"] == "grid" else None
        sampler = make_sampler(self.sampler["name"], self.sampler.get("options") or {}, self.sampler.get("seed"),
                               grid=grid)
        make_pruner(self.pruner)  # fails here, not in every job, on a bad pruner
        worker = sweep_workers.worker_index()
        sweep_dir = Path(self.config.hydra.sweep.dir).resolve()
        sweep_dir.mkdir(parents=True, exist_ok=True)
        if worker == 0:  # a worker's config differs only in workers=1
            OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        storage_spec = self.storage or str(sweep_dir / "optuna.journal")
        if not is_url(storage_spec):
            storage_spec = str(Path(storage_spec).resolve())
        storage = open_storage(storage_spec, heartbeat=self.heartbeat)
        study = optuna.create_study(storage=storage, study_name=self.study_name,
                                    sampler=sampler, directions=self.directions, load_if_exists=True)
        if [d.name.lower() for d in study.directions] != self.directions:
            raise ConfigError(f"study {self.study_name!r} in {storage_spec} has directions "
                              f"{[d.name.lower() for d in study.directions]}, not {self.directions}")
        seed = self.sampler.get("seed")
        own_seed = worker_seed(seed, len(study.get_trials(deepcopy=False)), worker)
        if own_seed != seed:
            study.sampler = make_sampler(self.sampler["name"], self.sampler.get("options") or {}, own_seed,
                                         grid=grid)
        study.set_user_attr(PRUNER_ATTR, self.pruner)
        n_trials = self.n_trials if grid is None else min(self.n_trials, math.prod(len(v) for v in grid.values()))
        log.info(f"Optuna study {self.study_name!r} in {storage_spec}: {len(study.trials)} trials so far, "
                 f"{n_trials} in all; sampler {self.sampler['name']}, pruner {self.pruner['name']}")
        procs = []
        if self.workers > 1 and worker == 0:
            procs = sweep_workers.start(self.workers, sweep_dir, [f"hydra.sweep.dir={_quote(str(sweep_dir))}",
                                                                  f"hydra.sweeper.storage={_quote(storage_spec)}"])
        try:
            returns = self._run_trials(study, storage, space, storage_spec, n_trials)
        except BaseException:
            sweep_workers.stop(procs)
            raise
        try:
            sweep_workers.wait(procs, sweep_dir)
        finally:  # a failed worker still leaves the study's best so far on record
            if worker == 0:
                self._log_best(study, sweep_dir)
        return returns

    def _run_trials(self, study, storage, space, storage_spec: str, n_trials: int) -> List[Any]:
        returns = []
        while True:
            for n in fail_stale_trials(storage, study._study_id):
                log.info(f"trial {n}: no heartbeat, its sweeper stopped; marked failed")
            with ask_lock(storage_spec):  # count and ask as one step among this machine's sweepers
                # trials a dead sweeper on this host left running go first: they resume where they stopped
                self.adopted += adopt_orphans(storage, study._study_id, max(self.n_jobs - len(self.adopted), 0))
                trials = [optuna.trial.Trial(study, i) for i in self.adopted[:self.n_jobs]]
                self.adopted = self.adopted[self.n_jobs:]
                for t in trials:
                    log.info(f"trial {t.number}: its sweeper process is gone; run again, from its checkpoint")
                remaining = n_trials - len(study.get_trials(deepcopy=False))  # every state, other processes' too
                trials += ask_trials(study, space.distributions, min(self.n_jobs - len(trials), max(remaining, 0)))
            if not trials:
                break
            batch = []
            for t in trials:
                t.set_user_attr(SWEEPER_ATTR, sweeper_id())
                batch.append(space.overrides(t.params) + [
                    f"trial.study={_quote(self.study_name)}", f"trial.storage={_quote(storage_spec)}",
                    f"trial.number={t.number}", f"hydra.sweep.subdir=trial_{t.number}"])
            try:
                self.validate_batch_is_legal(batch)
            except Exception as e:  # a search space the config does not accept fails every trial alike
                for t in trials:
                    t.set_user_attr("fail_reason", str(e))
                    study.tell(t, state=TrialState.FAIL)
                raise
            with heartbeats(storage, [t._trial_id for t in trials]):
                results = self.launcher.launch(batch, initial_job_idx=self.job_idx)
            self.job_idx += len(batch)
            for t, r in zip(trials, results):
                self._tell(study, t, r)
            returns.append(results)
        return returns

    # --- ends of trials --------------------------------------------------------------
    def _values(self, r) -> List[float]:
        if self.metrics == ["objective"]:
            return [float(r.return_value)]
        summary = json.loads((Path(r.hydra_cfg.hydra.runtime.output_dir) / "summary.json").read_text())
        return [float("nan") if summary.get(m) is None else float(summary[m]) for m in self.metrics]

    def _tell(self, study, trial, r) -> None:
        state = study._storage.get_trial(trial._trial_id).state
        if state.is_finished():  # another sweeper failed it while it ran: its heartbeats did not get through
            log.warning(f"trial {trial.number} was marked {state.name} by another sweeper while it ran; "
                        "its result stays in its run directory only")
            return
        if r.status == JobStatus.COMPLETED:
            values = self._values(r)
            if all(math.isfinite(v) for v in values):
                study.tell(trial, values)
                return
            reason = f"non-finite metrics {dict(zip(self.metrics, values))}"
        elif isinstance(r._return_value, optuna.TrialPruned):
            study.tell(trial, state=TrialState.PRUNED)
            log.info(f"trial {trial.number} pruned: {r._return_value}")
            return
        else:
            reason = f"{type(r._return_value).__name__}: {r._return_value}"
        trial.set_user_attr("fail_reason", reason[:2000])
        study.tell(trial, state=TrialState.FAIL)
        log.warning(f"trial {trial.number} failed ({reason}); the sweep goes on")

    def _log_best(self, study, sweep_dir: Path) -> None:
        done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        if not done:
            log.warning("no trial completed")
            return
        best = study.best_trials if len(self.directions) > 1 else [study.best_trial]
        out = [{"number": t.number, "values": t.values, "params": t.params,
                "run_dir": t.user_attrs.get("run_dir")} for t in best]
        (sweep_dir / "optuna_best.json").write_text(json.dumps(out, indent=2) + "\n")
        for b in out:
            log.info(f"best trial {b['number']}: values {b['values']} params {b['params']} ({b['run_dir']})")

