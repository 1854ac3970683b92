"""Trim finished runs' whole checkpoints to their policies: python -m results.trim_checkpoints DIR [DIR ...]

A run finished by this version keeps its learners' policies only in checkpoints/last.pt (no
rollout or unfinished episodes, no optimiser moments: 0.23 MB against 1.24 MB for PPO on Env 3),
which `results.publish --resumable` carries to the checkpoint store for cross-play, probes and
replays elsewhere. Runs finished before keep the whole state, which publish leaves out. This
rewrites each of those below every DIR as a run finished now would have: the learners are built
from the run's saved config, loaded, and saved with policy_state(); the file is renamed over the
old one only once it reads back with the same weights. Unfinished, failed and pruned runs and
checkpoints already trimmed are left as they are.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from config_error import ConfigError
from curriculum import checkpoint as checkpoints
from curriculum.run_dir import RunDirError, write_atomic
from results.convert_checkpoints import each_checkpoint, same


def trim(run_dir: Path) -> bool:
    """True if run_dir's checkpoint was whole and is now its policies; False if left as it is."""
    from curriculum.evaluation import saved_defenders, saved_policy
    try:
        status = json.loads((run_dir / "summary.json").read_text()).get("status")
    except (OSError, json.JSONDecodeError):
        return False
    ck = checkpoints.read(run_dir / checkpoints.CHECKPOINT, "trim")
    if status != "finished" or ck.get("policy_only"):
        return False
    # attackers against still defenders: a self-play run's final task has learned ones
    new = checkpoints.policies(ck, saved_policy(run_dir, opponents="still")[2],
                               saved_defenders(run_dir)[2] if "away" in ck else None)
    data = checkpoints.to_bytes(new)
    back = checkpoints.from_bytes(data, run_dir / checkpoints.CHECKPOINT)
    parts = [("agent", back["agent"], ck["agent"])] + ([("away", back["away"]["agent"], ck["away"]["agent"])]
                                                        if "away" in ck else [])
    for name, kept, whole in parts:  # every tensor that plays, bit for bit
        for key, value in kept.items():
            if key not in ("opt", "policy_opt", "value_opt", "buf", "cursor", "pending") and not same(value, whole[key]):
                raise RunDirError(f"trim: {run_dir}: the trimmed {name} state's {key!r} differs; left as it was")
    write_atomic(run_dir / checkpoints.CHECKPOINT, data)
    return True


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m results.trim_checkpoints", description=__doc__.splitlines()[0])
    p.add_argument("dirs", type=Path, nargs="+", help="run or study directories")
    args = p.parse_args(argv)

    def act(path: Path) -> bool:
        before = path.stat().st_size
        done = trim(path.parents[1])
        if done:
            print(f"trimmed: {path} ({before / 1e6:.2f} MB -> {path.stat().st_size / 1e6:.2f} MB)")
        return done

    counts = each_checkpoint(args.dirs, "trim_checkpoints", act, (RunDirError, ConfigError))
    if counts is None:
        return 2
    print(f"{counts[0]} trimmed, {counts[1]} left as they were")
    return 0


if __name__ == "__main__":
    sys.exit(main())
