"""Storage, sampler and pruner from config, shared by the sweeper and by each trial's job.

A storage is a URL (any SQLAlchemy RDB: sqlite:///..., postgresql://...) or a file path,
which means Optuna's JournalFileBackend: no server, safe for several processes on one
machine (file locks), the default under the sweep directory.
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import tempfile
import threading
import time
import warnings
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional

import numpy as np
import optuna
import sqlalchemy.exc
from optuna.storages import JournalStorage, RDBStorage
from optuna.storages.journal import JournalFileBackend
from optuna.trial import TrialState

from envs.config import ConfigError


class AskTellGridSampler(optuna.samplers.GridSampler):
    """Optuna's GridSampler calls study.stop() once the grid is used up, which raises outside
    study.optimize; the sweeper asks and tells, and stops at n_trials (capped at the grid's size)."""

    def after_trial(self, study, trial, state, values) -> None:
        pass


SAMPLERS = {"tpe": optuna.samplers.TPESampler, "random": optuna.samplers.RandomSampler,
            "cmaes": optuna.samplers.CmaEsSampler, "grid": AskTellGridSampler,
            "nsga2": optuna.samplers.NSGAIISampler}
PRUNERS = {"none": optuna.pruners.NopPruner, "median": optuna.pruners.MedianPruner,
           "successive_halving": optuna.pruners.SuccessiveHalvingPruner,
           "percentile": optuna.pruners.PercentilePruner, "hyperband": optuna.pruners.HyperbandPruner,
           "threshold": optuna.pruners.ThresholdPruner}
PRUNER_ATTR = "stepwise_pruner"  # study user attr: the pruner spec, so every job builds the same one


def is_url(storage: str) -> bool:
    return "://" in storage


def open_storage(storage: str, heartbeat: Optional[int] = None) -> optuna.storages.BaseStorage:
    """heartbeat: seconds between the heartbeats the sweeper records for its running trials
    in an RDB (see heartbeats); a journal file needs none, its sweepers share one machine."""
    if is_url(storage):
        for attempt in range(5):
            try:
                with warnings.catch_warnings():  # heartbeat_interval is "experimental" since Optuna 2.9
                    warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                    return RDBStorage(storage, heartbeat_interval=heartbeat)
            except ImportError as e:
                raise ConfigError(f"storage {storage!r}: its database driver is not installed "
                                  f"({e.__cause__ or e}); for PostgreSQL: pip install 'psycopg[binary]'") from None
            except sqlalchemy.exc.ArgumentError:
                raise ConfigError(f"hydra.sweeper.storage={storage!r} is not a database URL; allowed "
                                  "dialect://user:password@host/db (e.g. sqlite:///study.db) or a file path "
                                  "for a journal file") from None
            except sqlalchemy.exc.OperationalError as e:
                raise ConfigError(f"hydra.sweeper.storage={storage!r}: cannot connect "
                                  f"({str(e.orig).strip().splitlines()[0] if e.orig else e})") from None
            except sqlalchemy.exc.IntegrityError:
                # two processes creating Optuna's tables in a new database at once: the loser retries
                if attempt == 4:
                    raise
                time.sleep(0.5 + attempt)
    path = Path(storage)
    path.parent.mkdir(parents=True, exist_ok=True)
    return JournalStorage(JournalFileBackend(str(path)))


@contextlib.contextmanager
def ask_lock(storage: str) -> Iterator[None]:
    """Held while a sweeper counts the study's trials and asks new ones, so sweeper processes
    on this machine never ask past n_trials together. (Processes on other machines, sharing an
    RDB, are not covered: they may overshoot by one trial each.)"""
    if is_url(storage):
        path = Path(tempfile.gettempdir()) / f"stepwise-ask-{hashlib.sha1(storage.encode()).hexdigest()[:16]}.lock"
    else:
        path = Path(storage + ".ask-lock")  # not <journal>.lock: Optuna's journal file lock uses that name
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@contextlib.contextmanager
def heartbeats(storage: optuna.storages.BaseStorage, trial_ids: List[int]) -> Iterator[None]:
    """While a batch runs, record its trials' heartbeats, so that a sweeper on another machine
    can tell a live trial from one whose machine died (fail_stale_trials)."""
    interval = storage.get_heartbeat_interval() if isinstance(storage, RDBStorage) else None
    if interval is None:
        yield
        return
    stop = threading.Event()

    def beat() -> None:
        while True:
            for trial_id in trial_ids:
                storage.record_heartbeat(trial_id)
            if stop.wait(interval):
                return

    thread = threading.Thread(target=beat, name="stepwise-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def fail_stale_trials(storage: optuna.storages.BaseStorage, study_id: int) -> List[int]:
    """Fail, with the reason, RUNNING trials whose heartbeat stopped for over twice its
    interval (their sweeper's process or machine died); the trial numbers failed."""
    if not isinstance(storage, RDBStorage) or storage.get_heartbeat_interval() is None:
        return []
    failed = []
    for trial_id in storage._get_stale_trial_ids(study_id):  # BaseHeartbeat's own query
        try:
            storage.set_trial_user_attr(trial_id, "fail_reason", "no heartbeat for over "
                                        f"{2 * storage.get_heartbeat_interval()} s: its sweeper stopped")
            storage.set_trial_state_values(trial_id, TrialState.FAIL)
        except optuna.exceptions.UpdateFinishedTrialError:  # another sweeper failed it first
            continue
        failed.append(storage.get_trial_number_from_id(trial_id))
    return failed


def ask_trials(study: optuna.Study, distributions: Dict[str, Any], n: int) -> List[optuna.Trial]:
    """n new trials. Optuna's ask warns when the storage has heartbeats, expecting Study.optimize
    to record them; the sweeper records them itself (heartbeats)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used with Study.optimize")
        return [study.ask(distributions) for _ in range(n)]


def worker_seed(seed: Optional[int], trials_before: int, worker: int) -> Optional[int]:
    """The sampler seed of one sweeper process. A resumed study or a second worker gets a seed
    of its own, so it does not replay the proposals of the first sweep or of worker 0."""
    if seed is None or (trials_before, worker) == (0, 0):
        return seed
    return int(np.random.SeedSequence([seed, trials_before, worker]).generate_state(1)[0])


def _build(table: Dict[str, Any], kind: str, name: str, options: Dict[str, Any], **extra):
    if name not in table:
        raise ConfigError(f"hydra.sweeper.{kind}.name={name!r}: allowed {', '.join(table)}")
    try:
        return table[name](**extra, **options)
    except TypeError as e:  # an option the Optuna class does not take
        raise ConfigError(f"hydra.sweeper.{kind}.options for {name}: {e}") from None


def make_sampler(name: str, options: Dict[str, Any], seed: Optional[int], grid=None):
    if name == "grid":
        return _build(SAMPLERS, "sampler", name, options, search_space=grid, seed=seed)
    return _build(SAMPLERS, "sampler", name, options, seed=seed)


def make_pruner(spec: Optional[Dict[str, Any]]):
    spec = spec or {"name": "none", "options": {}}
    return _build(PRUNERS, "pruner", spec["name"], dict(spec.get("options") or {}))
