"""Copy a study's compact results into the repository: python -m results.publish SRC DST

For every run directory below SRC (a sweep or study dir), DST/<the run's path below SRC>/
gets .hydra/config.yaml (and overrides.yaml), summary.json, stages.json, eval.csv, provenance.json,
rerun.json, trial.json if any, and metrics.csv, updates.csv, curriculum.csv (and a self-play run's
away_updates.csv and ratings.csv) gzip-compressed (compare.py reads the .gz files as they are). An
Optuna sweep's own files at SRC go to DST too: optuna_best.json, and its study storage
optuna.journal gzip-compressed (python -m results.optuna_report reads the .gz).
Logs are left out. Runs without a
summary.json (still running or killed) are copied too, so a table of a study in
progress says which jobs are unfinished; run it again to refresh. Every file is
written to a temporary file and renamed, so a publish killed midway leaves no half file.
A finished run already published with the same summary.json is left as published (a
published file deleted since is copied again): until run.py wrote .hydra/ itself, a later
sitting that skipped it had Hydra rewrite its .hydra/ files with that day's composition, which
may hold options added since, at their defaults.
With --resumable, unfinished runs' checkpoints/last.pt (and a self-play run's pool/ snapshots),
and finished runs' last checkpoints, which hold their policies only (what results.crossplay,
results.probe, replay.py and opponent.anchors play), go to a checkpoint store (results/checkpoint_store.py: by default the git ref
refs/stepwise/checkpoints, replaced at every publish, or --store DIR), never into DST: a running
study published every 15 minutes adds its compact files to the history, not megabytes of
checkpoints that the next publish replaces.
results.restore takes them back.
"""
from __future__ import annotations

import argparse
import gzip
import io
import json
import sys
import tempfile
from pathlib import Path

from curriculum.run_dir import CHECKPOINT, DONE, POOL, RunDirError, write_atomic
from results.checkpoint_store import REF, Store, StoreError
from results.load import run_dirs

COPY = (".hydra/config.yaml", ".hydra/overrides.yaml", "summary.json", "stages.json", "eval.csv", "trial.json",
        "provenance.json", "rerun.json")  # what made each run, and (a rerun) its source
COMPRESS = ("metrics.csv", "updates.csv", "curriculum.csv", "away_updates.csv", "ratings.csv")  # the last two: self-play


def gzipped(path: Path) -> bytes:
    """path's bytes gzip-compressed, with its name in the header and no time stamp (so the
    same rows publish as the same bytes)."""
    buf = io.BytesIO()
    with gzip.GzipFile(filename=path.name, mode="wb", fileobj=buf, mtime=0) as g:
        g.write(path.read_bytes())
    return buf.getvalue()


def finished(run: Path) -> bool:
    try:
        return json.loads((run / "summary.json").read_text()).get("status") in DONE
    except (OSError, json.JSONDecodeError):
        return False


def policies_only(checkpoint: Path) -> bool:
    """Is this a finished run's checkpoint trimmed to its policies (small, 0.2-0.3 MB)? One a
    version from before the trim left whole (1-5 MB) stays out of the store."""
    from curriculum.checkpoint import read
    try:
        return bool(read(checkpoint, str(checkpoint)).get("policy_only"))
    except RunDirError:
        return False


def resume_files(run: Path, out: Path, tmp: Path) -> dict:
    """{published path: a copy in tmp} of what resuming `run` needs: its last checkpoint and the
    pool snapshots it names (self-play). A running job may snapshot, checkpoint and prune meanwhile,
    so the pool is copied before and after the checkpoint: a snapshot the copied checkpoint names
    was written before it and is deleted only once `window` newer ones exist and a later checkpoint
    is written, so one of the two copies has it (unless a job takes `window` snapshots meanwhile)."""
    files = {}

    def copy(name: str) -> None:
        try:
            data = (run / name).read_bytes()
        except FileNotFoundError:  # pruned since it was listed: no checkpoint we copy names it
            return
        (tmp / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp / name).write_bytes(data)
        files[out / name] = tmp / name

    def pool() -> list:
        return sorted(f"{POOL}/{f.name}" for f in (run / POOL).glob("*.pt"))

    for name in pool():
        copy(name)
    copy(CHECKPOINT)
    for name in pool():
        if out / name not in files:
            copy(name)
    return files


def publish(src: Path, dst: Path, resumable: bool = False, store: Path = None) -> list:
    runs = run_dirs(src)
    if not runs:
        raise SystemExit(f"publish: error: {src}: no run directories in it")
    # the checkpoints before the files: a running job's files then hold every row it counts
    if resumable:
        dst.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            kept = {}
            for i, run in enumerate(runs):
                if not (run / CHECKPOINT).exists():
                    continue
                if not finished(run):
                    kept.update(resume_files(run, dst / run.relative_to(src), Path(tmp) / str(i)))
                elif policies_only(run / CHECKPOINT):  # a finished run's policies, for cross-play and probes
                    kept[dst / run.relative_to(src) / CHECKPOINT] = run / CHECKPOINT
            Store(dst, store).replace(dst, kept)
    for run in runs:
        out = dst / run.relative_to(src)
        checkpoint = out / CHECKPOINT
        if checkpoint.exists():  # an earlier version published checkpoints here; the store holds them now
            checkpoint.unlink()
            if not any(checkpoint.parent.iterdir()):
                checkpoint.parent.rmdir()
        # published as it ended: only a published file gone since is copied again (a later
        # sitting changed nothing else but .hydra/, in Hydra's rewrite before run.py wrote it)
        ended = finished(run) and (out / "summary.json").exists() \
            and (out / "summary.json").read_bytes() == (run / "summary.json").read_bytes()
        for name in COPY:  # each file whole or not at all: a publish can be killed midway
            if (run / name).exists() and not (ended and (out / name).exists()):
                write_atomic(out / name, (run / name).read_bytes())
        stale = out / "summary.json"
        if not (run / "summary.json").exists() and stale.exists():
            stale.unlink()  # the run was restarted since the last publish
        for name in COMPRESS:
            if (run / name).exists() and not (ended and (out / f"{name}.gz").exists()):
                write_atomic(out / f"{name}.gz", gzipped(run / name))
    if (src / "optuna_best.json").exists():  # a sweep's study: its best trials and its storage
        write_atomic(dst / "optuna_best.json", (src / "optuna_best.json").read_bytes())
    if (src / "optuna.journal").exists():
        write_atomic(dst / "optuna.journal.gz", gzipped(src / "optuna.journal"))
    return runs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.publish", description=__doc__.splitlines()[0])
    p.add_argument("src", type=Path)
    p.add_argument("dst", type=Path)
    p.add_argument("--resumable", action="store_true",
                   help="also store unfinished runs' last checkpoints and finished runs' policies (not in DST), "
                   "for python -m results.restore")
    p.add_argument("--store", type=Path, help=f"with --resumable: a directory to store them in (default: the git "
                   f"ref {REF} of the repository holding DST)")
    args = p.parse_args(argv)
    if not args.src.is_dir():
        print(f"publish: error: {args.src}: no such directory", file=sys.stderr)
        return 2
    try:
        runs = publish(args.src, args.dst, args.resumable, args.store)
    except StoreError as e:
        print(f"publish: error: {e}", file=sys.stderr)
        return 2
    print(f"published {len(runs)} runs from {args.src} to {args.dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
