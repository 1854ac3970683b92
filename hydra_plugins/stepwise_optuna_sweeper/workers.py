"""Steady state on one machine: `hydra.sweeper.workers=N` runs N sweeper processes on one study.

Hydra's launcher API returns only when a whole batch has ended, so one sweeper with n_jobs=2
waits for its slower trial before starting the next pair. N sweeper processes with n_jobs=1
each start their next trial as soon as their own ends. The first process (this one) starts
the other N-1 as copies of its own command line, pinned to its sweep dir and storage, and
waits for them at the end. Each copy appends its output to <sweep dir>/worker_<k>.log.
"""
from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import List

from config_error import ConfigError

log = logging.getLogger(__name__)
WORKER_ENV = "STEPWISE_SWEEP_WORKER"  # set in a copy to its index (1..N-1); unset in the first process
# the copy gets these from the first process, not from the command line
_PINNED = re.compile(r"^[+~]*hydra\.(sweep\.dir|sweeper\.storage|sweeper\.workers)=")


def log_path(sweep_dir: Path, k: int) -> Path:
    return sweep_dir / f"worker_{k}.log"


def worker_index() -> int:
    return int(os.environ.get(WORKER_ENV, "0"))


def start(n: int, sweep_dir: Path, pinned: List[str]) -> List[subprocess.Popen]:
    """Start workers 1..n-1, each `python <this command line> <pinned overrides>`."""
    script = Path(sys.argv[0])
    if not script.is_file():
        raise ConfigError(f"hydra.sweeper.workers={n}: cannot restart {sys.argv[0]!r} as a worker; "
                          "run the sweep as `python run.py -m ...`")
    args = [a for a in sys.argv[1:] if not _PINNED.match(a)] + pinned + ["hydra.sweeper.workers=1"]
    procs = []
    for k in range(1, n):
        out = open(log_path(sweep_dir, k), "a")  # a resumed sweep appends
        procs.append(subprocess.Popen([sys.executable, str(script), *args], stdout=out, stderr=subprocess.STDOUT,
                                      env={**os.environ, WORKER_ENV: str(k)}))
        out.close()  # the child holds its own copy
        log.info(f"sweeper worker {k} started (pid {procs[-1].pid}, log {log_path(sweep_dir, k)})")
    return procs


def stop(procs: List[subprocess.Popen]) -> None:
    """After an error in the first process: the workers' running trials end as orphans."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        p.wait()


def wait(procs: List[subprocess.Popen], sweep_dir: Path) -> None:
    failed = [(k, p.wait()) for k, p in enumerate(procs, start=1)]
    failed = [(k, rc) for k, rc in failed if rc != 0]
    if failed:
        raise ConfigError("; ".join(f"sweeper worker {k} exited with code {rc} (see {log_path(sweep_dir, k)})"
                                    for k, rc in failed))
