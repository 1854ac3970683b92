"""Files of a run directory: .hydra/, metrics.csv, eval.csv, stages.json, summary.json, .lock
(checkpoints: curriculum/checkpoint.py).

JSON files and checkpoints are written to a temporary file and renamed, so a kill
leaves either the old or the new file, never half of one.
"""
from __future__ import annotations

import csv
import fcntl
import gzip
import json
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Dict, List

HYDRA_DIR = ".hydra"  # config.yaml, hydra.yaml, overrides.yaml (write_job_files)
LOCK = ".lock"  # held by the process running in the directory; holds its pid
CHECKPOINT = "checkpoints/last.pt"  # curriculum/checkpoint.py writes and reads it
POOL = "pool"  # a self-play run's snapshots (curriculum/pool.py)
DONE = ("finished", "failed", "pruned")  # a summary with one of these is final: rerunning repeats it
# (the names here, not beside torch: results.publish and restore copy files without importing it)
# the most a reader takes from a shared run directory's files (its own are far smaller)
CONFIG_BYTES, JSON_BYTES, CSV_BYTES = 1 << 20, 64 << 20, 1 << 30


class RunDirError(RuntimeError):
    """A run directory that cannot be used: the message says what is wrong."""


class RunDirBusy(RunDirError):
    """Another live process is running in this run directory."""


@contextmanager
def claimed(run_dir: Path):
    """Hold run_dir for this process while the block runs, so a second process (another
    terminal, another lane of the same study) cannot write into it too: it gets RunDirBusy.
    The OS drops the lock when the holder dies, even of kill -9. The file stays (unlinking
    it could let two processes each lock a different file of the same name). run_dir exists:
    Hydra made it for the job, and resume= checked it."""
    f = open(run_dir / LOCK, "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip() or "unknown"
        f.close()
        raise RunDirBusy(f"{run_dir} is being run by another process (pid {holder}); "
                         "wait for it to end, or stop it first") from None
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()}\n")
    f.flush()
    try:
        yield
    finally:
        f.close()  # releases the lock


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_job_files(run_dir: Path, files: Dict[str, str]) -> None:
    """A job's .hydra/ files (its config, Hydra's config, its overrides), written by run.py
    only once the job holds its directory and is to run in it: Hydra's own writing
    (hydra.output_subdir, null in conf/config.yaml) comes before a job can see the lock or
    find its run finished, so it overwrote the files of the run that made the directory."""
    for name, text in files.items():
        write_atomic(run_dir / HYDRA_DIR / name, text.encode())


def write_json(path: Path, obj) -> None:
    write_atomic(path, (json.dumps(obj, indent=2, default=float) + "\n").encode())


class CsvLog:
    """Append-only CSV with a fixed header; rows are flushed as written."""

    def __init__(self, path: Path, columns: List[str], keep_rows: int = 0):
        self.path, self.columns = path, columns
        if keep_rows and path.exists():
            self.columns = self._truncate(keep_rows)  # a run resumed by a later version keeps its header
            self.f = open(path, "a", newline="")
        else:
            self.f = open(path, "w", newline="")
            self.f.write(",".join(columns) + "\n")
        self.writer = csv.DictWriter(self.f, fieldnames=self.columns, extrasaction="ignore")

    def _truncate(self, keep_rows: int) -> List[str]:
        """Keep the header and the first keep_rows rows (those the checkpoint accounts for);
        return the header's columns."""
        with open(self.path, newline="") as f:
            lines = f.read().splitlines(keepends=True)
        if len(lines) - 1 < keep_rows:
            raise RunDirError(f"{self.path} has {len(lines) - 1} rows but the checkpoint expects "
                              f"{keep_rows}: the run directory was modified")
        write_atomic(self.path, "".join(lines[:keep_rows + 1]).encode())
        return next(csv.reader(lines[:1]))

    def write(self, row: dict) -> None:
        self.writer.writerow(row)

    def flush(self) -> None:
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


def read_rows(path: Path) -> List[dict]:
    """A CSV file's rows as dicts of text, or its published copy path.gz's (none if neither exists)."""
    gz = path.with_name(path.name + ".gz")
    if not path.exists() and not gz.exists():
        return []
    with (open(path, newline="") if path.exists() else gzip.open(gz, "rt", newline="")) as f:
        return list(csv.DictReader(f))


def inside(path: Path, root: Path, where: str, max_bytes: int) -> Path:
    """path, if it is a regular file of at most max_bytes whose real location (symlinks
    followed) lies inside root: a shared run directory may not make a reader open a file
    elsewhere on this machine, or read a file of any size."""
    path, real = Path(path), Path(path).resolve()
    if not real.is_relative_to(Path(root).resolve()):
        raise RunDirError(f"{where}: {path} points outside its run directory (to {real}); not read")
    if not real.is_file():
        raise RunDirError(f"{where}: {path} is not a regular file")
    size = real.stat().st_size
    if size > max_bytes:
        raise RunDirError(f"{where}: {path} is {size} bytes, more than the {max_bytes} allowed")
    return path
