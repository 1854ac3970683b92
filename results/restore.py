"""Turn published results back into run directories: python -m results.restore PUBLISHED RUNS

The inverse of `python -m results.publish --resumable`: every run below PUBLISHED gets
RUNS/<its path below PUBLISHED>/ with its config, summary, stages and eval files, its
.csv.gz files unpacked, and its last checkpoint (an unfinished run's, with a self-play run's
pool/; a finished run's policies) from the checkpoint store the publish used (results/checkpoint_store.py: the git ref by
default, or --store DIR). Running the
study's command with hydra.sweep.dir=RUNS then skips the finished runs and resumes the
others from their checkpoints, row for row as if they had never stopped. A published Optuna
search gets its study storage back too (optuna.journal, and optuna_best.json), so the same
sweep command continues the search: its trials left running resume, the rest are asked anew.
A run directory or journal that already exists in RUNS is left as it is (nothing written is
lost). An unfinished run whose checkpoint the store lacks is named on stderr: it starts over.
"""
from __future__ import annotations

import argparse
import gzip
import shutil
import sys
from pathlib import Path

from curriculum.run_dir import CHECKPOINT, POOL
from results.checkpoint_store import REF, Store
from results.load import run_dirs
from results.publish import COMPRESS, COPY


def restore(published: Path, runs: Path, store: Path = None) -> tuple:
    """(restored, kept, lacking): the run directories written, those already in `runs` and left
    alone, and the unfinished ones written without a checkpoint (the store had none for them)."""
    found = run_dirs(published)
    if not found:
        raise SystemExit(f"restore: error: {published}: no published runs in it")
    stored = Store(published, store)
    restored, kept, lacking = [], [], []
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
        unfinished = not (run / "summary.json").exists()
        # its checkpoint (a finished run's: its policies) and, unfinished, its (self-play) pool
        for path in (run / CHECKPOINT, *(stored.below(run / POOL) if unfinished else [])):
            data = stored.fetch(path)
            if data is not None:
                out_file = tmp / Path(path).resolve().relative_to(run.resolve())
                out_file.parent.mkdir(parents=True, exist_ok=True)
                out_file.write_bytes(data)
        if unfinished and not (tmp / CHECKPOINT).exists():
            lacking.append(out)
        for name in COMPRESS:
            if (run / f"{name}.gz").exists():
                with gzip.open(run / f"{name}.gz", "rb") as f, open(tmp / name, "wb") as g:
                    shutil.copyfileobj(f, g)
        tmp.rename(out)
        restored.append(out)
    _restore_search(published, runs)
    return restored, kept, lacking


def _restore_search(published: Path, runs: Path) -> None:
    """A published Optuna search's storage and best trials back beside its trials' run dirs."""
    journal = runs / "optuna.journal"
    if (published / "optuna.journal.gz").exists() and not journal.exists():
        tmp = journal.with_name(journal.name + ".restoring")
        with gzip.open(published / "optuna.journal.gz", "rb") as f, open(tmp, "wb") as g:
            shutil.copyfileobj(f, g)
        tmp.rename(journal)
    best = runs / "optuna_best.json"
    if (published / "optuna_best.json").exists() and not best.exists():
        shutil.copyfile(published / "optuna_best.json", best)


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
    restored, kept, lacking = restore(args.published, args.runs, args.store)
    unfinished = sum((r / CHECKPOINT).exists() and not (r / "summary.json").exists() for r in restored)
    policies = sum((r / CHECKPOINT).exists() and (r / "summary.json").exists() for r in restored)
    print(f"restored {len(restored)} runs to {args.runs} ({unfinished} to resume from a checkpoint"
          + (f", {policies} finished with their policies" if policies else "") + ")"
          + (f"; {len(kept)} already there, left as they are" if kept else ""))
    if lacking:  # published --resumable elsewhere, or with --store DIR that was not given here
        where = args.store or "the git ref " + REF
        print(f"restore: warning: {len(lacking)} unfinished runs have no checkpoint in {where} and start "
              f"over: {', '.join(r.name for r in lacking)} (published with --store DIR? give the same "
              "--store here)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
