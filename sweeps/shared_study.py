"""What several sweeper processes on one study need: a machine-wide lock around counting and
asking trials, taking over the trials of sweepers that died on this host (a dead pid: the trial
runs again and resumes from its checkpoint, whatever the storage) and failing those of sweepers
elsewhere that stopped (in an RDB, stopped heartbeats), and a sampler seed of each process's own.
"""
from __future__ import annotations

import contextlib
import logging
import os
import socket
import fcntl
import hashlib
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional

import numpy as np
import optuna
from optuna.storages import RDBStorage
from optuna.trial import TrialState

from sweeps.study import is_url

log = logging.getLogger(__name__)
SWEEPER_ATTR = "sweeper"  # trial user attr host:pid:boot, to find trials whose sweeper died


def _boot() -> str:
    """This boot's id (Linux), so a pid recorded before a restart is not taken for a live
    process that reuses the number (a new sitting often runs on a freshly booted machine)."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


def sweeper_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}:{_boot()}"


@contextlib.contextmanager
def ask_lock(storage: str) -> Iterator[None]:
    """Held while a sweeper counts the study's trials and asks new ones, so sweeper processes
    on this machine never ask past n_trials together. (Processes on other machines, sharing an
    RDB, are not covered: they may overshoot by one trial each.)"""
    if storage.startswith("sqlite:///") and storage != "sqlite:///:memory:":
        path = Path(storage[len("sqlite:///"):].split("?")[0] + ".ask-lock")  # beside the database, gone with it
    elif is_url(storage):  # a server's database: no file of its own here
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
            try:
                for trial_id in trial_ids:
                    storage.record_heartbeat(trial_id)
            except Exception as e:  # a database blip must not end the beats for good
                log.warning(f"heartbeat not recorded ({type(e).__name__}: {e}); retrying in {interval} s")
            if stop.wait(interval):
                return

    thread = threading.Thread(target=beat, name="stepwise-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def _fail(storage: optuna.storages.BaseStorage, trial_id: int, reason: str) -> bool:
    """Mark another process's RUNNING trial FAIL with its reason; False if it had already ended."""
    try:
        storage.set_trial_user_attr(trial_id, "fail_reason", reason)
        storage.set_trial_state_values(trial_id, TrialState.FAIL)
    except optuna.exceptions.UpdateFinishedTrialError:  # another sweeper failed it first
        return False
    return True


def _owner(trial) -> List[str]:
    """[host, pid, boot] of the sweeper that runs a trial (its SWEEPER_ATTR), "" where unknown."""
    return (str(trial.user_attrs.get(SWEEPER_ATTR, "")).split(":") + ["", ""])[:3]


def fail_stale_trials(storage: optuna.storages.BaseStorage, study_id: int) -> List[int]:
    """Fail, with the reason, RUNNING trials whose heartbeat stopped for over twice its
    interval (their sweeper's process or machine died); the trial numbers failed. A trial of a
    sweeper on this host is left to adopt_orphans, which sees by its pid whether it is gone
    and then resumes it from its checkpoint (a sitting that ended loses no trial)."""
    if not isinstance(storage, RDBStorage) or storage.get_heartbeat_interval() is None:
        return []
    reason = f"no heartbeat for over {2 * storage.get_heartbeat_interval()} s: its sweeper stopped"
    host = socket.gethostname()
    return [storage.get_trial_number_from_id(trial_id)
            for trial_id in storage._get_stale_trial_ids(study_id)  # BaseHeartbeat's own query
            if _owner(storage.get_trial(trial_id))[0] != host and _fail(storage, trial_id, reason)]


def adopt_orphans(storage: optuna.storages.BaseStorage, study_id: int, limit: Optional[int] = None) -> List[int]:
    """RUNNING trials whose sweeper process on this host no longer exists (killed, or its
    session ended) become this sweeper's, to run again in their own run directories, where
    run.py resumes them from their last checkpoint; the trial ids, at most `limit` of them (what
    the sweeper runs next: the rest wait for the next sweeper that asks, so two sweepers started
    together share them rather than one queueing them all). Call it under ask_lock, so two
    sweepers on this host never adopt one trial."""
    host, this_boot, mine = socket.gethostname(), _boot(), []
    for t in storage.get_all_trials(study_id, deepcopy=False, states=(TrialState.RUNNING,)):
        if limit is not None and len(mine) >= limit:
            break
        name, pid, boot = _owner(t)
        gone = pid.isdigit() and (boot and boot != this_boot or not _alive(int(pid)))  # another boot: gone
        if name == host and gone:
            storage.set_trial_user_attr(t._trial_id, SWEEPER_ATTR, sweeper_id())
            storage.set_trial_user_attr(t._trial_id, "resumed", int(t.user_attrs.get("resumed", 0)) + 1)
            mine.append(t._trial_id)
    return mine


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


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
