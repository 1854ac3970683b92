"""Storage, sampler and pruner from config, shared by the sweeper and by each trial's job.

A storage is a URL (any SQLAlchemy RDB: sqlite:///..., postgresql://...) or a file path,
which means Optuna's JournalFileBackend: no server, safe for several processes on one
machine (file locks), the default under the sweep directory.
"""
from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any, Dict, Optional

import optuna
import sqlalchemy.exc
from optuna.storages import JournalStorage, RDBStorage
from optuna.storages.journal import JournalFileBackend

from config_error import ConfigError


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


# PostgreSQL's codes for "already exists": a type or table another process made between this
# one's check and its CREATE (unique_violation, duplicate_object, duplicate_table)
_ALREADY_EXISTS = {"23505", "42710", "42P07"}


def made_by_another(e: sqlalchemy.exc.DBAPIError) -> bool:
    """Whether an error opening a storage is two processes creating Optuna's tables in a new
    database at once; the loser retries and finds them made."""
    code = getattr(e.orig, "sqlstate", None) or getattr(e.orig, "pgcode", None)
    return isinstance(e, sqlalchemy.exc.IntegrityError) or code in _ALREADY_EXISTS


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
            except (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.ProgrammingError) as e:
                if not made_by_another(e) or attempt == 4:
                    raise
                time.sleep(0.5 + attempt)
    path = Path(storage)
    path.parent.mkdir(parents=True, exist_ok=True)
    return JournalStorage(JournalFileBackend(str(path)))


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
