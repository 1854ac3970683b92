"""Turn published results back into run directories: python -m results.restore PUBLISHED RUNS

The inverse of `python -m results.publish --resumable`: every run below PUBLISHED gets
RUNS/<its path below PUBLISHED>/ with its config, summary, stages and eval files, its
.csv.gz files unpacked, and (for an unfinished run) its last checkpoint (and a self-play run's
pool/) from the checkpoint store the publish used (results/checkpoint_store.py: the git ref by
default, or --store DIR). Running the
study's command with hydra.sweep.dir=RUNS then skips the finished runs and resumes the
others from their checkpoints, row for row as if they had never stopped. A run
directory that already exists in RUNS is left as it is (nothing written is lost).
"""
from __future__ import annotations

import argparse
import gzip
import shutil
import sys
from pathlib import Path

from curriculum.run_dir import CHECKPOINT, POOL
from results.checkpoint_store import Store
from results.load import run_dirs
from results.publish import COMPRESS, COPY


def restore(published: Path, runs: Path, store: Path = None) -> tuple:
    """(restored, kept): the run directories written, and those already in `runs` and left alone."""
    found = run_dirs(published)
    if not found:
        raise SystemExit(f"restore: error: {published}: no published runs in it")
    stored = Store(published, store)
    restored, kept = [], []
    for run in found:
        out = runs / run.relative_to(published)
        if out.exists():
            kept.append(out)
            continue
        tmp = out.with_name(out.name + ".restoring")  # a kill leaves no half-restored run dir
        shutil.rmtree(tmp, ignore_errors=True)
        for name in (*COPY, CHECKPOINT):  # a checkpoint in the published dir: from an earlier version
            if (run / name).exists():
                (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(run / name, tmp / name)
        if not (run / "summary.json").exists():  # unfinished: its checkpoint and (self-play) pool
            for path in (run / CHECKPOINT, *stored.below(run / POOL)):
                data = stored.fetch(path)
                if data is not None:
                    out_file = tmp / Path(path).resolve().relative_to(run.resolve())
                    out_file.parent.mkdir(parents=True, exist_ok=True)
                    out_file.write_bytes(data)
        for name in COMPRESS:
            if (run / f"{name}.gz").exists():
                with gzip.open(run / f"{name}.gz", "rb") as f, open(tmp / name, "wb") as g:
                    shutil.copyfileobj(f, g)
        tmp.rename(out)
        restored.append(out)
    return restored, kept


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.restore", description=__doc__.splitlines()[0])
    p.add_argument("published", type=Path, help="a directory written by python -m results.publish")
    p.add_argument("runs", type=Path, help="where the run directories go (the study's hydra.sweep.dir)")
    p.add_argument("--store", type=Path, help="the directory publish --store wrote checkpoints to "
                   "(default: the git ref of the repository holding PUBLISHED)")
    args = p.parse_args(argv)
    if not args.published.is_dir():
        print(f"restore: error: {args.published}: no such directory", file=sys.stderr)
        return 2
    restored, kept = restore(args.published, args.runs, args.store)
    unfinished = sum((r / CHECKPOINT).exists() for r in restored)
    print(f"restored {len(restored)} runs to {args.runs} ({unfinished} to resume from a checkpoint)"
          + (f"; {len(kept)} already there, left as they are" if kept else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
